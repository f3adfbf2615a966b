"""Every recorded reference flight (``tests/system/reference_flights.py``) flies bit for bit as recorded:
the plant state, the estimate, the controller output and the telemetry after every ``advance`` step.
A deliberate change of behaviour re-records them (``python tests/system/reference_flights.py record``)
and says why in its commit."""
from __future__ import annotations

import pytest

import reference_flights as R


@pytest.mark.parametrize("name", list(R.FLIGHTS))
def test_reference_flight_is_unchanged(name):
    want = R.load().get(name)
    assert want is not None, f"no recording of {name}: run reference_flights.py record {name}"
    got = R.fly(name)
    assert not R.first_difference(want, got), f"{name} {R.first_difference(want, got)}"
