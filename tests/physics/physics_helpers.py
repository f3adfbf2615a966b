"""Shared helpers for the physics tests."""
import numpy as np

from physics import Plant, PlantParams, State

# Plant with every dissipative / external term off: the conservative rigid-body-plus-rod system.
NO_DRAG = {"air": {"quad_drag": 0.0, "load_cd": 0.0}}


def no_drag_params(**extra) -> PlantParams:
    data = {k: dict(v) for k, v in NO_DRAG.items()}
    for sec, body in extra.items():
        data.setdefault(sec, {}).update(body)
    return PlantParams.from_dict(data)


def raw_tension(plant: Plant, state: State, volts=np.zeros(4)) -> float:
    """The tension the kernel computes at ``state`` (not clamped at zero like ``Outputs.tension``)."""
    from physics import layout as Lx

    plant.derivatives(state.t, state, volts)
    return float(plant._aux[Lx.AUX.TENSION])


def aux(plant: Plant, state: State, volts=np.zeros(4)) -> np.ndarray:
    plant.derivatives(state.t, state, volts)
    return plant._aux.copy()
