"""RC input from a ground station (sans-IO): RC_CHANNELS_OVERRIDE and MANUAL_CONTROL ->
``vehicle.rc_override`` (channel -> pulse in s, 0 releases), with ArduPilot's rules (GCS_Common.cpp
``handle_rc_channels_override`` / ``handle_manual_control``, GCS_MAVLink_Copter.cpp
``handle_manual_control_axes``):

* only from the system SYSID_MYGCS (QGC, MAVProxy, dronekit: 255; MAVSDK: 245, so set SYSID_MYGCS 245
  for it, as with ArduPilot); ArduPilot drops the others silently, here a STATUSTEXT says why (once per
  :data:`gcs_bridge.outbox.REPEAT_S` wall seconds);
* RC_CHANNELS_OVERRIDE (addressed to us or broadcast): channels 1-8: UINT16_MAX leaves the channel as
  it is, 0 releases it to the receiver; channels 9-16: 0 and UINT16_MAX leave it, UINT16_MAX-1 releases
  it; 17-18 do not exist (NUM_RC_CHANNELS). A value is taken as sent, as ArduPilot's ``radio_in``
  (RC_CHANNELS reports it; sticks read it within RCn_MIN..MAX, switches not beyond 800..2200 µs); one
  outside 800..2200 µs is said (once per REPEAT_S), as ArduPilot does not;
* MANUAL_CONTROL (``target`` our system): x (pitch, forward positive: onto the pitch channel reversed),
  y (roll), r (yaw) -1000..1000 and z (throttle) 0..1000 onto the RCMAP_* channels' RCn_MIN..MAX
  (:func:`gcs_bridge.convert.manual_axis_to_pulse_us`); an axis at INT16_MAX releases its channel; a
  negative z drops the message (ArduCopter has no negative thrust); the buttons do nothing (ArduCopter
  4.5 maps none);
* RC_OVERRIDE_TIME: each overridden channel lapses that long after its last override (-1 never; 0:
  overrides are ignored), counted in **wall** seconds (the GCS sends in its own clock, as the GCS
  heartbeat: docs/architecture.md "Which clock each timer counts") -> ``vehicle.rc_override_timeout``,
  which the vehicle takes as RC loss when a stick lapses.

A 500 Hz stream costs a dictionary update per message: nothing queues, nothing is said per message.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from gcs_bridge.outbox import REPEAT_S

UINT16_MAX, INT16_MAX = 65535, 32767
RC_CHANNELS = 16                    # ArduPilot's NUM_RC_CHANNELS
PULSE_MIN_US, PULSE_MAX_US = 800, 2200   # beyond these a pulse is said (ArduPilot: RC_MIN/MAX_LIMIT_PWM)


class RcInputService:
    def __init__(self, vehicle, outbox, sysid: int):
        self.vehicle = vehicle
        self.out = outbox
        self.sysid = int(sysid)
        self._last: dict[int, float] = {}      # channel -> wall time of its last override

    # -- input -----------------------------------------------------------------------------------
    def _from_gcs(self, m, peer, what: str) -> bool:
        mine = int(self.vehicle.params["SYSID_MYGCS"])
        src = m.get_srcSystem()
        if src == mine:
            return True
        self.out.statustext(f"{what} ignored: from system {src}, SYSID_MYGCS is {mine}", mav.MAV_SEVERITY_WARNING,
                            peer, repeat_s=REPEAT_S)
        return False

    def _apply(self, pulses_us: dict[int, int], peer, wall_time: float, what: str) -> None:
        if not pulses_us:
            return
        bad = [f"{ch}: {us} us" for ch, us in pulses_us.items() if us and not PULSE_MIN_US <= us <= PULSE_MAX_US]
        if bad:
            self.out.statustext(f"{what}: channel {', '.join(bad)} outside {PULSE_MIN_US}..{PULSE_MAX_US} us "
                                f"(taken as sent, as ArduPilot)", mav.MAV_SEVERITY_INFO, peer, repeat_s=REPEAT_S)
        res = self.vehicle.rc_override({ch: C.pulse_us_to_s(us) for ch, us in pulses_us.items()})
        if not res.ok:
            self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)
            return
        for ch, us in pulses_us.items():
            if us:
                self._last[ch] = wall_time
            else:
                self._last.pop(ch, None)

    def on_override(self, m, peer, wall_time: float, sim_time: float) -> None:
        """RC_CHANNELS_OVERRIDE (the router checks the target)."""
        if not self._from_gcs(m, peer, "RC override"):
            return
        pulses = {}
        for ch in range(1, RC_CHANNELS + 1):
            v = getattr(m, f"chan{ch}_raw", UINT16_MAX if ch <= 8 else 0)
            if ch <= 8:
                if v != UINT16_MAX:
                    pulses[ch] = int(v)
            elif v not in (0, UINT16_MAX):
                pulses[ch] = 0 if v == UINT16_MAX - 1 else int(v)
        self._apply(pulses, peer, wall_time, "RC override")

    def on_manual_control(self, m, peer, wall_time: float, sim_time: float) -> None:
        """MANUAL_CONTROL: the four axes onto the stick channels (RCMAP_*)."""
        if int(m.target) != self.sysid or not self._from_gcs(m, peer, "MANUAL_CONTROL"):
            return
        if int(m.z) < 0:
            return
        p = self.vehicle.params
        pulses = {}
        for stick, value, offset, scaler, rev in (("ROLL", m.y, 1000, 2000.0, False), ("PITCH", m.x, 1000, 2000.0, True),
                                                  ("THROTTLE", m.z, 0, 1000.0, False), ("YAW", m.r, 1000, 2000.0, False)):
            ch = int(p[f"RCMAP_{stick}"])
            if int(value) == INT16_MAX:
                pulses[ch] = 0
            else:
                pulses[ch] = C.manual_axis_to_pulse_us(int(value), int(p[f"RC{ch}_MIN"]), int(p[f"RC{ch}_MAX"]),
                                                       offset, scaler, rev)
        self._apply(pulses, peer, wall_time, "MANUAL_CONTROL")

    # -- the timer -------------------------------------------------------------------------------
    def _timeout(self) -> float:
        t = float(self.vehicle.params["RC_OVERRIDE_TIME"])
        return t if t > 0 else math.inf

    def poll(self, wall_time: float, sim_time: float) -> None:
        timeout = self._timeout()
        gone = sorted(ch for ch, w in self._last.items() if wall_time - w >= timeout)
        if gone:
            for ch in gone:
                del self._last[ch]
            self.vehicle.rc_override_timeout(gone)

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: the first override to lapse."""
        if not self._last:
            return math.inf, math.inf
        return math.inf, min(self._last.values()) + self._timeout()
