"""The vehicle's winch controller (ArduPilot's ``AP_Winch``): DO_WINCH as a command and a mission item
drives the plant's drum (:meth:`physics.plant.Plant.winch`, docs/physics.md "The winch").

ArduPilot's three control modes (``AP_Winch::ControlMode``): RELAXED (the motor is not driven), POSITION
(``release_length``: a target length, the rate WINCH_POS_P x the length error within WINCH_RATE_MAX, as
``AP_Winch_PWM::control_winch``) and RATE (``set_desired_rate``: within +-WINCH_RATE_MAX). What differs:

* the drum is not back-drivable (its brake holds it whenever its set-point is zero), so RELAXED stops it
  where it is instead of letting the line run free;
* the length is measured (the drum's encoder, as the Daiwa winch reports it), not integrated from the
  commanded rate as the PWM backend does; within :data:`ARRIVED_M` of a target the drum stops and brakes;
* a stall (reeling in against more than the drum's torque limit: a snag) stops the controller: rate 0,
  braked, a WARNING, WINCH_STATUS not HEALTHY; the next command moves it again (AP_Winch has no stall, the Daiwa retries);
* a rate that has run the drum to an end (it brakes there) becomes 0.

WINCH_TYPE 0: no winch for the GCS (DO_WINCH refused, no WINCH_STATUS, no winch component); a value
other than 0 is refused unless the configuration fits a drum (``plant: winch: {enabled: 1}``). With one,
the configuration sets WINCH_TYPE 1 unless its ``params`` say otherwise (autopilot/config.py).
Simulation time; per navigation tick only while the drum is driven (:attr:`WinchControl.busy`).
"""
from __future__ import annotations

import math

from autopilot.interface import WinchStatus
from mission import winch as W
from mission.params import P, ParamDef
from mission.status import Label, Result, Severity

ARRIVED_M = 0.01        # m: a length target this close is reached (the drum stops and brakes)
RETRACTED_M = 0.005     # m: this close to the drum's shortest line it reports FULLY_RETRACTED

WINCH_PARAMS: list[ParamDef] = [
    P("WINCH_TYPE", "int", 0, 0, 2, "", "Winch type (ArduPilot's): 0 none (DO_WINCH refused, no WINCH_STATUS, no winch component), 1 PWM, 2 Daiwa: either drives the configured drum (`plant: winch: {enabled: 1}`, which sets 1); other than 0 refused without one"),
    P("WINCH_RATE_MAX", "float", 1.0, 0, 10, "m/s", "Winch deploy or retract rate maximum: DO_WINCH's rates and the length control's are limited to it (the drum's own limit, winch.rate_max, also applies)"),
    P("WINCH_POS_P", "float", 1.0, 0.01, 10, "", "Winch length control P gain: the line's rate (m/s) is this times the length error (m), within WINCH_RATE_MAX"),
]


class ControlMode(Label):
    RELAXED = "relaxed"
    POSITION = "position"
    RATE = "rate"


def type_problem(value: float, fitted: bool) -> str:
    """Why WINCH_TYPE ``value`` is refused on a vehicle with (``fitted``) or without a drum ('' if not)."""
    if value != 0 and not fitted:
        return (f"WINCH_TYPE {value:g}: no winch fitted (the configuration's plant winch.enabled is 0): "
                f"only 0 is valid")
    return ""


class WinchControl:
    """The winch of a vehicle whose plant has a drum: ``plant`` (its ``winch``, ``params``), the
    parameter store, ``say(text, severity)``."""

    def __init__(self, plant, params, say):
        self._plant = plant
        self.params = params
        self._say = say
        pp = plant.params
        self.min_length, self.max_length = float(pp.winch_min_length), float(pp.winch_max_length)
        self.load_length = float(pp.cable_length)    # the line the canister was loaded at (LOAD_PAYLOAD)
        self.max_tension = float(pp.winch_max_tension)
        self.mode = ControlMode.RELAXED             # as AP_Winch starts (WINCH_OPTIONS' "spin freely")
        self.length_desired = math.nan
        self.rate_desired = 0.0
        self._limit = 0.0                           # the length move's speed limit (m/s)
        self._arrived = True
        self._ticks = 0                             # navigation ticks since the rate was set
        self.stalled = False                        # stopped by a stall, until the next command
        params.on_change(self._param_changed)

    @property
    def enabled(self) -> bool:
        return int(self.params["WINCH_TYPE"]) != 0

    @property
    def busy(self) -> bool:
        """The drum is driven: the navigation tick steps the controller (length loop, stall)."""
        return (self.mode == ControlMode.POSITION and not self._arrived) or \
            (self.mode == ControlMode.RATE and self.rate_desired != 0.0)

    def _param_changed(self, name: str, value: float) -> None:
        if name == "WINCH_TYPE" and value == 0:
            self._drive(ControlMode.RELAXED, 0.0)

    def _rate_max(self) -> float:
        return max(0.0, self.params.si("WINCH_RATE_MAX"))

    def _drive(self, mode: ControlMode, rate: float) -> None:
        self.mode, self.rate_desired, self._ticks = mode, rate, 0
        self._plant.winch(rate)

    # ---------------------------------------------------------------------------------- commands
    def command(self, req: W.WinchRequest, line_length: float) -> Result:
        """A parsed DO_WINCH (:func:`mission.winch.parse`) with the line ``line_length`` m out now."""
        if not self.enabled:
            return Result.failed("Winch: none (WINCH_TYPE 0)")
        a, vmax = req.action, self._rate_max()
        self.stalled = False
        if a == W.RELAXED:
            self._drive(ControlMode.RELAXED, 0.0)
        elif a == W.HOLD:
            self._drive(ControlMode.RATE, 0.0)
        elif a == W.RATE_CONTROL:
            rate = min(max(req.rate, -vmax), vmax)     # AP_Winch::set_desired_rate's constrain
            if rate != req.rate:
                self._say(f"Winch: rate {req.rate:g} m/s limited to WINCH_RATE_MAX {vmax:g} m/s", Severity.INFO)
            self._drive(ControlMode.RATE, rate)
        else:
            if a == W.RELATIVE_LENGTH_CONTROL:
                target, limit = line_length + req.length, req.rate
                if not (self.min_length - ARRIVED_M <= target <= self.max_length + ARRIVED_M):
                    return Result.denied(
                        f"Winch: length {target:.2f} m ({line_length:.2f} m {req.length:+g} m) beyond the drum "
                        f"({self.min_length:g}..{self.max_length:g} m)")
                target = min(max(target, self.min_length), self.max_length)
                # (AP_Winch::release_length's text, WINCH_OPTIONS' default "verbose output")
                self._say(f"Winch: lowering {req.length:4.1f}m to {target:4.1f}m", Severity.INFO)
            elif a == W.LOAD_PAYLOAD:
                target, limit = self.load_length, 0.0
            else:                                   # RETRACT, LOCK: in to the drum's end, braked there
                self._drive(ControlMode.RATE, -vmax)
                return Result.accepted()
            self.length_desired, self._limit, self._arrived = target, (limit if limit > 0 else vmax), False
            self.mode = ControlMode.POSITION
            self._length_step(line_length)
        return Result.accepted()

    # ------------------------------------------------------------------------ the navigation tick
    def step(self, truth) -> None:
        """While :attr:`busy`: a stall stops the drum; the length loop sets the rate (``truth``: the
        plant's outputs at this navigation tick)."""
        if truth.winch_stalled and self.rate_desired < 0.0:
            self._say(f"Winch: stalled reeling in at {truth.tension:.1f} N (limit {self.max_tension:g} N): "
                      f"stopped at {truth.line_length:.2f} m", Severity.WARNING)
            self._arrived, self.stalled = True, True
            self._drive(ControlMode.RATE, 0.0)
            return
        if self.mode == ControlMode.POSITION:
            self._length_step(float(truth.line_length))
        else:
            self._ticks += 1
            if truth.winch_braked and self._ticks > 1:  # at an end of the drum (the tick after the
                self._drive(ControlMode.RATE, 0.0)      # command it may not have released yet): stopped

    def _length_step(self, line_length: float) -> None:
        err = self.length_desired - line_length
        if abs(err) < ARRIVED_M:
            self._arrived = True
            rate = 0.0
        else:
            lim = min(self._limit, self._rate_max())
            rate = min(max(err * self.params.si("WINCH_POS_P"), -lim), lim)
        if rate != self.rate_desired:
            self.rate_desired = rate
            self._plant.winch(rate)

    # ------------------------------------------------------------------------------- telemetry
    def status(self, truth) -> WinchStatus | None:
        """What WINCH_STATUS says now (None: WINCH_TYPE 0, no winch for the GCS)."""
        if not self.enabled:
            return None
        L, v = float(truth.line_length), float(truth.line_speed)
        return WinchStatus(line_length=L, line_speed=v, tension=float(truth.tension),
                           healthy=not (truth.winch_stalled or self.stalled), fully_retracted=L <= self.min_length + RETRACTED_M,
                           moving=not truth.winch_braked, driven=self.mode != ControlMode.RELAXED,
                           mode=str(self.mode), length_desired=self.length_desired, rate_desired=self.rate_desired)
