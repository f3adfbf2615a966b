"""Run-time choice between the controllers (``CTRL_TYPE``: 0 PID, 1 PD-ADRC) with bumpless transfer.

On a switch the incoming controller is reset from the current estimate with ``u_init`` = the
outgoing controller's last *achieved* command (U1..U4) and takes over its position-loop integrators,
virtual targets, yaw target and motor model, so the first voltages equal the last ones.
"""
from __future__ import annotations

from autopilot.control.adrc import PDADRC
from autopilot.control.base import ControlOutput, Estimate, Setpoint
from autopilot.control.common import Frame
from autopilot.control.pid import CascadePID

TYPES = {0: "PID", 1: "ADRC"}


def make_controller(kind, frame: Frame | None = None, params=None, **overrides):
    """``kind`` 0/"PID"/"pid" or 1/"ADRC"/"adrc"."""
    k = str(kind).upper()
    if k in ("0", "PID"):
        return CascadePID(frame, params, **overrides)
    if k in ("1", "ADRC", "PDADRC", "PD-ADRC"):
        return PDADRC(frame, params, **overrides)
    raise ValueError(f"unknown controller {kind!r} (0 PID, 1 ADRC)")


class SwitchingController:
    """Holds both controllers; ``select`` (or a change of ``CTRL_TYPE`` in the bound store) switches
    at the next update without a jump. Controller parameter changes in the store are applied live."""

    def __init__(self, frame: Frame | None = None, params=None, initial=None, **overrides):
        self.frame = frame or Frame.from_plant()
        self.ctrls = {0: CascadePID(self.frame, params, **overrides), 1: PDADRC(self.frame, params, **overrides)}
        if initial is None:
            initial = int(self.ctrls[0].g["CTRL_TYPE"])
        self.active = self._index(initial)
        self._want = self.active
        self._est: Estimate | None = None
        self.switches: list[tuple[float, str]] = []
        if params is not None and hasattr(params, "on_change"):
            params.on_change(self._param_changed)

    @staticmethod
    def _index(kind) -> int:
        k = str(kind).upper()
        if k in ("0", "PID"):
            return 0
        if k in ("1", "ADRC", "PDADRC", "PD-ADRC"):
            return 1
        raise ValueError(f"unknown controller {kind!r} (0 PID, 1 ADRC)")

    @property
    def name(self) -> str:
        return self.ctrls[self.active].name

    @property
    def current(self):
        return self.ctrls[self.active]

    def select(self, kind) -> None:
        """Request a switch; it happens at the next :meth:`update` (bumpless)."""
        self._want = self._index(kind)

    def _param_changed(self, name: str, value: float) -> None:
        if name == "CTRL_TYPE":
            self.select(int(value))
        elif name.startswith(("PID_", "ADRC_", "CTRL_", "ANGLE_MAX")):
            import math

            ch = {"max_tilt": math.radians(value / 100.0)} if name == "ANGLE_MAX" else {name: value}
            for c in self.ctrls.values():
                c.configure(ch)

    def reset(self, est: Estimate, u_init=None) -> None:
        self.ctrls[self.active].reset(est, u_init)

    def update(self, est: Estimate, sp: Setpoint, dt: float) -> ControlOutput:
        if self._want != self.active:
            old = self.ctrls[self.active]
            new = self.ctrls[self._want]
            new.reset(est, u_init=old.last_Ua, outer=old)
            self.active = self._want
            self.switches.append((est.t, new.name))
        return self.ctrls[self.active].update(est, sp, dt)
