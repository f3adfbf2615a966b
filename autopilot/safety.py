"""The vehicle's reaction to what its safety rules find, a mixin of :class:`autopilot.vehicle.Vehicle`: the
crash checks' findings (:mod:`autopilot.crash`: said, and a crash stops the motors with FS_CRASH_CHECK) and
the failsafes' trips (:mod:`autopilot.failsafe`: the battery, the fence, the EKF, the GCS link, the radio),
announced with ArduCopter's words and answered as :func:`autopilot.failsafe.respond` decides for the present
mode and situation."""
from __future__ import annotations

from autopilot.failsafe import Situation, Trip, apply, battery_lands, respond
from autopilot.flight import Phase
from autopilot.modes import Mode
from mission.executor import MissionState
from mission.status import Severity


class Safety:
    """Mixin: needs the vehicle's ``params``, ``crash``, ``fs``, ``loop``, ``flight``, ``flight_mode``,
    ``mode``, ``executor``, ``pilot``, ``rc``, ``home``, ``armed``, ``landed``, ``flying``, ``time_s``,
    ``_truth``, ``_gravity``, ``say``, ``disarm_now``, ``_over_water``, ``_crash_attitude`` and
    ``_health_failsafes``, ``motor_testing``."""

    def _check_crash(self, t: float) -> None:
        """The plant's events since the last tick (autopilot.crash): a crash stops the motors."""
        tr = self._truth
        stop = self.params.si("FS_CRASH_CHECK") >= 1
        found = self.crash.check(t, tr.events, tr, self._gravity, stop_motors=stop)
        att = self._crash_attitude(t)
        for f in found + ([att] if att is not None else []):
            self.say(f.text, f.severity)
            if f.crash and self.armed and stop:
                self.disarm_now(f"crash: {f.kind.replace('_', ' ')}")

    def _check_failsafes(self) -> None:
        tr = self._truth
        for trip in (self.fs.battery(self.time_s, float(tr.battery_voltage), float(tr.charge_drawn_mah)),
                     self.fs.fence(self.armed, self.loop.estimate.pos, self.home, self.time_s,
                                   self.flight.phase == Phase.LAND or self.landed),
                     self._health_failsafes(self.time_s)):
            if trip is not None:
                self._failsafe(trip)

    def _failsafe(self, trip: Trip) -> None:
        """Announce a tripped failsafe and do what :func:`autopilot.failsafe.respond` decides for the
        present mode (in AUTO the mission is paused by the mode change)."""
        ex = self.executor
        mission = self.mode in (Mode.AUTO, Mode.AUTO_RTL) and ex is not None and ex.state == MissionState.ACTIVE
        sit = Situation(mode=self.mode, flying=self.flying, mission_active=mission,
                        sampling_mission=mission and ex.has_samples,
                        over_water=(mission and ex.sampling) or self._over_water(self.loop.estimate.pos),
                        landing=self.flight.phase == Phase.LAND, autopilot_mode=self.flight_mode.is_autopilot,
                        battery_lands=battery_lands(self.fs, self.params), armed=self.armed,
                        requires_position=self.flight_mode.requires_position,
                        manual_throttle=self.flight_mode.manual_throttle,
                        throttle_zero=self.pilot is not None and self.pilot.throttle_zero)
        r = respond(trip, sit, self.params)
        if r.notice:
            self.say(r.notice, Severity.NOTICE)        # (ArduCopter's own words first)
        lead = r.announce or "Failsafe"           # (ArduCopter's words where it has them: the radio's)
        self.say(r.text or f"{lead}: {trip.what}: {r.outcome}", Severity.CRITICAL if r.critical else Severity.WARNING)
        apply(r, self)

    def gcs_heartbeat(self, sysid: int) -> None:
        if self.fs.gcs_regained():
            self.say("GCS link regained", Severity.NOTICE)

    def gcs_link_lost(self) -> None:
        if self.motor_testing:
            return                   # ArduCopter turns the GCS failsafe off for the motor test
        trip = self.fs.gcs_lost()
        if trip is not None:
            if int(self.params["FS_GCS_ENABLE"]) != 0:
                self.rc.clear_overrides()   # ArduCopter's failsafe_gcs_on_event: the GCS's sticks are gone
            self._failsafe(trip)
