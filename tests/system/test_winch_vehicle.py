"""The vehicle flies a plant with a winch (issue 29 part 1: the physics; the interface is part 2): the
drum's command reaches the plant the vehicle steps in its own kernel, and the emulator's default
(no winch) has none."""
from __future__ import annotations

import numpy as np
import pytest

from autopilot.modes import Mode
from autopilot.sitl import build_vehicle


def _winch_vehicle(tmp_path, controller):
    cfg = tmp_path / "winch.yaml"
    cfg.write_text("plant:\n  winch: {enabled: 1, max_length: 4.0}\n")
    return build_vehicle(str(cfg), controller=controller, seed=1, state_dir=tmp_path / "state")


def _hold(v, seconds):
    """Fly ``seconds`` in 0.1 s advances; the largest horizontal distance from the start and altitude change."""
    p0 = v.loop.state.pos
    dh = dz = 0.0
    for _ in range(int(round(seconds / 0.1))):
        v.advance(0.1)
        p = v.loop.state.pos
        dh = max(dh, float(np.hypot(*(p[:2] - p0[:2]))))
        dz = max(dz, abs(float(p[2] - p0[2])))
    return dh, dz


@pytest.mark.parametrize("controller", ["adrc", "pid"])
def test_the_vehicle_hovers_while_the_winch_pays_out_and_reels_in(tmp_path, controller):
    """A GUIDED hover at 6 m; the drum pays out to its 4 m end at 0.5 m/s, stops and brakes there, then
    reels the canister back to 0.25 m and brakes: the canister hangs l below the attachment each time and
    the quad holds its point (within 0.2 m, 0.2 m in height) throughout, its controllers unchanged."""
    v = _winch_vehicle(tmp_path, controller)
    plant = v.loop.plant
    v.advance(1.5)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(6.0).ok
    v.advance(12.0)
    assert plant.outputs(v.loop.state).winch_braked
    plant.winch(0.5)
    dh, dz = _hold(v, 10.0)
    o = plant.outputs(v.loop.state)
    assert o.winch_braked and abs(o.line_length - 4.0) < 1e-3 and o.taut
    assert abs((o.pos[2] - plant.params.cable_r_pen) - o.load_pos[2] - o.line_length) < 0.01
    assert dh < 0.2 and dz < 0.2, (dh, dz)
    plant.winch(-0.5)
    dh, dz = _hold(v, 10.0)
    o = plant.outputs(v.loop.state)
    assert o.winch_braked and abs(o.line_length - 0.25) < 1e-3 and o.taut
    assert dh < 0.2 and dz < 0.2, (dh, dz)


def test_the_default_vehicle_has_no_winch(tmp_path):
    v = build_vehicle(state_dir=tmp_path)
    with pytest.raises(ValueError, match="no winch fitted"):
        v.loop.plant.winch(0.5)
    assert not v.loop.plant.params.winch_enabled
