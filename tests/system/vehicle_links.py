"""The system tests' shared fixture: import it into a test module (``from vehicle_links import
vehicle_link``; a conftest.py here would shadow tests/gcs_bridge/conftest.py, which tests import by name)."""
from __future__ import annotations

import pytest
from pymavlink import mavutil

from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.testing import free_port


@pytest.fixture
def vehicle_link(tmp_path):
    """start(speedup, home=None, port=None, tlog=None, config=None) -> (vehicle, runner, port): the real
    vehicle (its state in ``tmp_path``; ``config``: a configuration file) behind the bridge, UDP to
    ``port`` (a free one unless given), every frame in the ``tlog`` (a TlogWriter) if given; closed at the
    end, and the runner must not have failed."""
    made = []

    def start(speedup="max", home=None, port=None, tlog=None, config=None):
        v = build_vehicle(config, seed=0, state_dir=tmp_path / f"state{len(made)}", home=home)
        port = port or free_port()
        r = Runner(v, speedup=speedup, outs=[("127.0.0.1", port)], tlog=tlog)
        made.append(r)
        r.start()
        return v, r, port

    yield start
    for r in made:
        r.close()
        assert r.error is None, r.error


def tlog_messages(path) -> list:
    """(wall s, message) of every frame in the .tlog at ``path``."""
    m = mavutil.mavlink_connection(str(path))
    out = []
    while True:
        msg = m.recv_match()
        if msg is None:
            return out
        out.append((msg._timestamp, msg))
