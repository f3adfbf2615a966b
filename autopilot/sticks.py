"""The vehicle's RC: the GCS's overrides (VehicleAPI), and the navigation tick's reading of the radio
(:class:`autopilot.rc.Radio`): the throttle failsafe, the pilot's sticks for the stick-flown modes
(:func:`autopilot.pilot.demand`), the flight-mode switch (FLTMODE_CH, FLTMODE1..6) and the auxiliary
switches (RCn_OPTION), as ArduCopter's ``RC_Channel_Copter.cpp`` / ``radio.cpp``; and SMART_RTL's path
(:mod:`autopilot.srtl`), sampled with the flight recorder.

Switches act on a change of position (debounced 200 ms, as ArduPilot), never on the position they have
at boot (ArduPilot would apply the flight-mode switch's and run some auxiliary functions at boot: SITL's
receiver would put the vehicle in STABILIZE). The switches are not read during the radio failsafe.

A mixin of :class:`autopilot.vehicle.Vehicle` (part of its VehicleAPI facade, split by job): it uses the
vehicle's ``params``, ``armed``, ``mode``, ``change_mode``, ``say``, ``arm``, ``disarm``, ``gripper``,
``_failsafe`` and the loop's estimate.
"""
from __future__ import annotations

from autopilot import rc
from autopilot.flight import Flight, Phase
from autopilot.modes import Mode, mode_by_number
from autopilot.pilot import demand
from autopilot.srtl import SmartRtlPath
from mission.status import Result, Severity

#: RCn_OPTION values that switch modes (ArduCopter's AUX_FUNC numbering -> mode): HIGH enters the mode,
#: leaving HIGH returns to the flight-mode switch's mode if still in it (do_aux_function_change_mode)
AUX_MODES = {4: Mode.RTL, 16: Mode.AUTO, 18: Mode.LAND, 33: Mode.BRAKE, 42: Mode.SMART_RTL, 55: Mode.GUIDED,
             56: Mode.LOITER, 68: Mode.STABILIZE, 69: Mode.POSHOLD, 70: Mode.ALT_HOLD, 72: Mode.CIRCLE,
             99: Mode.AUTO_RTL}
AUX_GRIPPER, AUX_ARMDISARM, AUX_DISARM = 19, 153, 81   # LOW release / HIGH grab; HIGH arm / LOW disarm; HIGH disarm
AUX_NAMES = {7: "Save WP", 9: "Camera Trigger", 11: "Fence", 31: "Motor Emergency Stop", 41: "ArmDisarm"}


class Sticks:
    def _init_radio(self) -> None:
        self.rc = rc.Radio(self.params)
        self.pilot = None                  # the pilot's Demand this tick (None: no pilot)
        self.smart_rtl = SmartRtlPath(self.params)
        self._rc_logged = self.rc.pulses
        self._aux_options = self._read_aux_options()
        self._fm_pulse = -1.0                # s, the flight-mode channel's pulse at its last read
        self.params.on_change(self._rc_param_changed)
        self.loop.set_rc(self._rc_logged)   # (the onboard log's RCIN)

    @property
    def rc_pulses(self) -> tuple[float, ...]:
        """s, what each channel 1..16 reads (overrides over the receiver)."""
        return self.rc.pulses

    @property
    def hover_thrust(self) -> float:
        """N, what mid-stick holds in STABILIZE: the frame with its empty canister (MOT_THST_HOVER)."""
        fr = self.loop.controller.frame
        return (fr.mass + fr.canister_mass) * fr.g

    # ---------------------------------------------------------------------------- VehicleAPI
    def rc_override(self, pulses: dict) -> Result:
        """RC_CHANNELS_OVERRIDE / MANUAL_CONTROL from the GCS: channel (1..16) -> pulse (s; 0 releases
        it). Refused while RC_OVERRIDE_TIME is 0 (overrides disabled)."""
        if not self.rc.override(pulses):
            return Result.denied("RC override ignored: RC_OVERRIDE_TIME is 0 (overrides disabled)")
        return Result.accepted()

    def rc_override_timeout(self, channels) -> None:
        """The GCS's overrides of ``channels`` lapsed (RC_OVERRIDE_TIME in the GCS's clock: the bridge
        counts it)."""
        self.rc.expire(channels)

    # ---------------------------------------------------------------------------- the tick
    def _radio_step(self, t: float) -> None:
        """Read the radio: the throttle failsafe, the pilot's sticks, the switches; SMART_RTL's path."""
        r = self.rc
        event = r.read(t, self.armed)
        if r.pulses != self._rc_logged:
            self._rc_logged = r.pulses
            self.loop.set_rc(r.pulses)
        if event == "on":
            trip = self.fs.radio_lost(r.failsafe_why)
            if trip is not None:
                self._failsafe(trip)
        elif event == "off" and self.fs.radio_regained():
            self.say("Radio Failsafe Cleared", Severity.WARNING)
        self.pilot = demand(r.sticks(), self.params) if r.pilot else None
        if r.valid:
            self._switches(t)

    def _sample_path(self) -> None:
        """SMART_RTL's path takes the flight recorder's sample (flying, not in SMART_RTL)."""
        if self.flying and self.mode != Mode.SMART_RTL:
            text = self.smart_rtl.sample(self.loop.estimate.pos)
            if text:
                self.say(text, Severity.WARNING)

    def _path_bound(self):
        """(the path's last point, SRTL_ACCURACY) while :meth:`_sample_path` would add a point to a
        sample farther than that from it, else None: a watched run keeps inside it
        (:mod:`autopilot.watch`)."""
        path = self.smart_rtl
        if self.flying and self.mode != Mode.SMART_RTL and path.active and path.points:
            return path.points[-1], self.params.si("SRTL_ACCURACY")
        return None

    def _read_aux_options(self) -> dict[int, int]:
        """Channel -> RCn_OPTION of the channels that have one (ArduPilot reads no other switch)."""
        return {n: int(self.params[f"RC{n}_OPTION"]) for n in range(1, rc.RC_CHANNELS + 1)
                if int(self.params[f"RC{n}_OPTION"]) != 0}

    def _rc_param_changed(self, name: str, value: float) -> None:
        if name.startswith("RC") and name.endswith("_OPTION"):
            self._aux_options = self._read_aux_options()

    def _switches(self, t: float) -> None:
        r = self.rc
        fm = int(self.params["FLTMODE_CH"])
        ms = r.mode_switch                   # (read again only when its pulse moved, it debounces or was reset)
        if 1 <= fm <= rc.RC_CHANNELS and (r.pulses[fm - 1] != self._fm_pulse or not ms.settled or ms.current is None):
            self._fm_pulse = r.pulses[fm - 1]
            pos = rc.mode_position(self._fm_pulse)
            if ms.update(pos, t):
                self._mode_switch(pos)
        elif not 1 <= fm <= rc.RC_CHANNELS and not ms.settled:
            ms.update(None, t)               # (no mode switch to read: a reset has nothing to wait for)
        for n, option in self._aux_options.items():      # (a switch without a function is not read:
            pos = rc.switch_position(r.pulses[n - 1])     # ArduPilot's read_aux)
            if r.switches[n].update(pos, t) and n != fm:
                self._aux(n, option, pos)

    def _mode_switch(self, pos: int) -> None:
        """The flight-mode switch moved to position ``pos`` (0..5): FLTMODE<pos+1>."""
        number = int(self.params[f"FLTMODE{pos + 1}"])
        mode = mode_by_number(number)
        res = self.set_mode(mode if mode is not None else number)
        if not res.ok:
            self.say(res.reason or f"Flight mode change to {number} failed", Severity.WARNING)

    def _aux(self, n: int, option: int, pos: int) -> None:
        """Channel ``n``'s switch moved to ``pos`` (rc.LOW/MIDDLE/HIGH); its RCn_OPTION ``option``."""
        res = None
        if option == 0:
            return
        if option in AUX_MODES:
            mode = AUX_MODES[option]
            if pos == rc.HIGH:
                res = self.change_mode(mode)
            elif self.mode == mode:
                self.rc.mode_switch.reset()      # back to the flight-mode switch's mode
        elif option == AUX_GRIPPER:
            if pos != rc.MIDDLE:
                res = self.gripper(1.0 if pos == rc.HIGH else 0.0)
        elif option == AUX_ARMDISARM:
            res = self.arm() if pos == rc.HIGH else (self.disarm() if pos == rc.LOW else None)
        elif option == AUX_DISARM:
            res = self.disarm() if pos == rc.HIGH else None
        else:
            name = AUX_NAMES.get(option, "")
            self.say(f"RC{n}_OPTION {option}{f' ({name})' if name else ''}: not offered on this vehicle", Severity.INFO)
        if res is not None and not res.ok:
            self.say(res.reason, Severity.WARNING)

    def _throttle_low(self) -> bool:
        """The auto-disarm may count: no pilot, or the pilot's throttle at its bottom."""
        return self.pilot is None or self.pilot.throttle_zero

    @property
    def _radio_busy(self) -> bool:
        """The radio counts something at the next reads, or a pilot flies (the navigation tick has work)."""
        return not self.rc.settled

    def _radio_due(self) -> float:
        """s, the next read with work for the watch: the radio's no-input timeout."""
        return self.rc.next_due()

    # ---------------------------------------------------------------------------- the mode context
    def fly_pilot(self, **sticks) -> None:
        """A pilot's sticks this tick (:meth:`autopilot.flight.FlightPhases.pilot`); from ground idle a
        bumpless start of the controller."""
        if self.landed and self.flight.phase == Phase.IDLE:
            self.loop.reset_controller()
        self.nav.pilot(self.loop.estimate, self.time_s, **sticks)

    def idle_on_ground(self) -> None:
        """Touched down under a pilot: the motors at ground idle (ArduCopter's land_complete)."""
        self.flight = Flight(Phase.IDLE, self.time_s, yaw=float(self.loop.estimate.euler[2]))
