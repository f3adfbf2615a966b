import pytest

from physics import Environment, Plant, PlantParams
from physics_helpers import no_drag_params


@pytest.fixture
def seed_params() -> PlantParams:
    return PlantParams.from_seed()


@pytest.fixture
def calm_plant() -> Plant:
    return Plant(no_drag_params(), environment=Environment())
