"""``slung-sitl run``'s own argument helpers (the command itself runs in test_cli.py and
tests/gcs_bridge/test_bridge_real_vehicle.py)."""
from __future__ import annotations

import pytest

from slung_sitl.run import parse_home


def test_parse_home():
    assert parse_home("47.1,8.2,400,90") == (47.1, 8.2, 400.0, 90.0)
    with pytest.raises(ValueError):
        parse_home("99,8,0,0")
