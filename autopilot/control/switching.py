"""Run-time choice between the controllers of :mod:`autopilot.control.table` (``CTRL_TYPE``) with
bumpless transfer.

On a switch the incoming controller is reset from the current estimate with ``U0`` = the outgoing
controller's last *achieved* command (U1..U4) and takes over its position-loop integrators, virtual
targets, yaw target and motor model, so the first voltages equal the last ones. The switch itself runs
inside the control loop's kernel (:mod:`autopilot.loop`) at the first tick after :meth:`select`.
"""
from __future__ import annotations

import math

from autopilot.control import table
from autopilot.control.common import Frame


class SwitchingController:
    """One controller of each row of the table (index = ``CTRL_TYPE``); ``select`` (or a change of
    ``CTRL_TYPE`` in the bound store) asks for a switch at the next tick. Controller parameter changes
    in the store are applied live to all of them."""

    def __init__(self, frame: Frame | None = None, params=None, initial=None, **overrides):
        self.frame = frame or Frame.from_plant()
        self.ctrls = {r.type: r.cls(self.frame, params, **overrides) for r in table.TABLE}
        if initial is None:
            initial = int(self.ctrls[0].g["CTRL_TYPE"])
        self.active = table.parse(initial)
        self.wanted = self.active
        self.switches: list[tuple[float, str]] = []
        self._prefixes = table.COMMON_PREFIXES + tuple(r.prefix for r in table.TABLE)
        if params is not None and hasattr(params, "on_change"):
            params.on_change(self._param_changed)

    @property
    def name(self) -> str:
        return self.ctrls[self.active].name

    @property
    def current(self):
        return self.ctrls[self.active]

    @property
    def controllers(self) -> tuple:
        """The controllers in ``CTRL_TYPE`` order."""
        return tuple(self.ctrls[r.type] for r in table.TABLE)

    def select(self, kind) -> None:
        """Ask for a switch to ``kind`` (see :func:`autopilot.control.table.parse`) at the next tick."""
        self.wanted = table.parse(kind)

    def switched(self, t: float) -> None:
        """The loop reports the switch to :attr:`wanted`, done at estimate time ``t`` (s)."""
        self.active = self.wanted
        self.switches.append((t, self.name))

    def set_line_length(self, length: float) -> None:
        """The cable's length now (m: a winch's line), to every controller
        (:meth:`autopilot.control.base.ControllerBase.set_line_length`)."""
        for c in self.ctrls.values():
            c.set_line_length(length)

    def _param_changed(self, name: str, value: float) -> None:
        if name == "CTRL_TYPE":
            self.select(int(value))
        elif name.startswith(self._prefixes):
            ch = {"max_tilt": math.radians(value / 100.0)} if name == "ANGLE_MAX" else {name: value}
            for c in self.ctrls.values():
                c.configure(ch)
