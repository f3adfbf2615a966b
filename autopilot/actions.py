"""The vehicle's actions besides flying to targets, as GCS commands and as the mission's DO items (one
implementation for both: a command calls these, AUTO calls :meth:`Actions.do_action` with what the
executor queued): where the nose points (CONDITION_YAW, ROI: :mod:`autopilot.heading`), the servo and
relay outputs (:mod:`autopilot.outputs`), the canister's gripper (:mod:`autopilot.gripper`), the
landing sequence (DO_LAND_START: AUTO_RTL, :mod:`autopilot.modes.auto_rtl`), the winch (DO_WINCH:
:mod:`autopilot.winch`; ``winch`` None without a drum) and, from a mission, DO_FENCE_ENABLE
(:mod:`autopilot.fencing`).

A mixin of :class:`autopilot.vehicle.Vehicle` (part of its VehicleAPI facade, split by job): it uses the
vehicle's ``flight``, ``heading``, ``params``, ``time_s``, ``say``, ``change_mode`` and the loop's plant.
"""
from __future__ import annotations

from autopilot import heading as H
from autopilot.gripper import Gripper
from autopilot.modes import Mode
from autopilot.outputs import Outputs
from autopilot.winch import WinchControl, type_problem
from mission import winch as W
from mission.nav import DoAction, YawRequest
from mission.status import Result, Severity


class Actions:
    def _init_actions(self) -> None:
        self.outputs = Outputs()
        self.grip = Gripper(self.loop.plant.release_load, lambda text: self.say(text, Severity.INFO))
        plant = self.loop.plant
        fitted = bool(plant.params.winch_enabled)
        why = type_problem(self.params["WINCH_TYPE"], fitted)
        if why:                       # (a stored value from a configuration that had a drum)
            self.params.set("WINCH_TYPE", 0, persist=False)
            self.say(f"{why}; set to 0", Severity.WARNING)
        self.params.add_check("WINCH_TYPE", lambda v: type_problem(v, fitted))
        self.winch = WinchControl(plant, self.params, self.say) if fitted else None
        self._attach_offset = float(self.loop.controller.frame.r_pen)   # m, the pendulum's below the line

    @property
    def heading(self):
        """What points the nose now (:mod:`autopilot.heading`), None: the yaw is held."""
        return self.nav.heading

    @heading.setter
    def heading(self, h) -> None:
        self.nav.heading = h

    def _actions_step(self, t: float) -> None:
        """The navigation tick's share: repeating outputs, a moving gripper, the winch (and what follows
        its line: the input shaper, the LQR's model)."""
        if self.outputs.busy:
            self.outputs.step(t)
        if self.grip.moving:
            self.grip.step(t)
        if self.winch is not None:
            if self.winch.busy:
                self.winch.step(self._truth)
            self._retune_shaper()
            self.loop.controller.set_line_length(float(self._truth.line_length))

    def _retune_shaper(self) -> None:
        """The input shaper's pendulum is the line out now (the drum's encoder) plus the attachment
        offset: its frequency follows the winch (each navigation tick; without a winch the configured
        cable's, set once)."""
        self.shaper.set_length(float(self._truth.line_length) + self._attach_offset)

    @property
    def _actions_busy(self) -> bool:
        """An output or the gripper moves: the navigation tick has work at every period."""
        return self.outputs.busy or self.grip.moving or self.nav.heading is not None or \
            (self.winch is not None and self.winch.busy)

    # ---------------------------------------------------------------------------- VehicleAPI
    def set_yaw(self, yaw: float, rate: float = 0.0, turn: int = 0, relative: bool = False) -> Result:
        return H.condition_yaw(self, YawRequest(yaw, rate, turn, relative))

    def set_roi(self, point) -> Result:
        return H.set_roi(self, point)

    def set_servo(self, channel: int, pwm: int) -> Result:
        return self.outputs.set_servo(channel, pwm)

    def repeat_servo(self, channel: int, pwm: int, count: int, cycle_s: float) -> Result:
        return self.outputs.repeat_servo(channel, pwm, count, cycle_s, self.time_s)

    def set_relay(self, relay: int, state: float) -> Result:
        return self.outputs.set_relay(relay, state)

    def repeat_relay(self, relay: int, count: int, cycle_s: float) -> Result:
        return self.outputs.repeat_relay(relay, count, cycle_s, self.time_s)

    def gripper(self, action: float) -> Result:
        return self.grip.command(action, int(self.params["GRIP_ENABLE"]) == 1, self.time_s)

    def do_winch(self, instance: float, action: float, length: float, rate: float,
                 component: bool = False) -> Result:
        """DO_WINCH: params 1-4 read as ArduCopter's (:func:`mission.winch.parse`; the winch component
        takes more actions), then the controller's (:mod:`autopilot.winch`); no winch first, as ArduCopter."""
        if self.winch is None or not self.winch.enabled:
            return self.winch_request(None)
        return self.winch_request(W.parse(instance, action, length, rate,
                                          W.COMPONENT_ACTIONS if component else W.ARDUPILOT_ACTIONS))

    def winch_request(self, req) -> Result:
        """A parsed DO_WINCH (or the reason it was refused) carried out."""
        if self.winch is None:
            return Result.failed("Winch: none (WINCH_TYPE 0: no winch fitted)")
        if isinstance(req, str):
            return Result.denied(req)
        return self.winch.command(req, float(self._truth.line_length))

    def land_start(self) -> Result:
        """DO_LAND_START (MAVProxy's ``land``): ArduCopter jumps to the mission's nearest DO_LAND_START
        and flies it in AUTO_RTL; the mode's entry says why it cannot."""
        return self.change_mode(Mode.AUTO_RTL)

    def do_action(self, a: DoAction) -> Result:
        """A mission DO item's action (:class:`mission.nav.DoAction`); a refusal is said with its item."""
        v = a.value
        if a.kind == "yaw":
            r = H.condition_yaw(self, v)
        elif a.kind == "roi":
            r = H.set_roi(self, v)
        elif a.kind == "servo":
            r = self.set_servo(*v)
        elif a.kind == "repeat_servo":
            r = self.repeat_servo(*v)
        elif a.kind == "relay":
            r = self.set_relay(*v)
        elif a.kind == "repeat_relay":
            r = self.repeat_relay(*v)
        elif a.kind == "gripper":
            r = self.gripper(v)
        elif a.kind == "fence":
            r = self.fence_enable(*v)
        elif a.kind == "winch":
            r = self.winch_request(v)
        else:
            r = Result.failed(f"unknown action {a.kind!r}")
        if not r.ok:
            self.say(f"Mission: item {a.seq}: {r.reason}", Severity.WARNING)
        return r
