"""Telemetry streams (sans-IO): what the vehicle says without being asked, and the requests that tune it.

* HEARTBEAT at 1 Hz of **sim** time (and at once after a mode or arming change), the canister's own
  heartbeat with it; every stream of :data:`gcs_bridge.telemetry.BUILDERS` at its interval in sim time
  (defaults :data:`~gcs_bridge.telemetry.DEFAULT_RATES_HZ`), as a SITL autopilot's scheduler does,
  each on the grid of its interval (:func:`next_slot`), so that streams of related rates fall due in
  the same poll. Nothing is done (no telemetry snapshot is taken) while no timer is due; the earliest
  one is :meth:`TelemetryStreams.next_due`, which the pacing loop sleeps until.
  At a high speed-up no stream is sent more than once per poll nor more than ``max_stream_wall_hz``
  times per **wall** second (above its requested rate), so a GCS keeps up with ``--speedup max``.
* REQUEST_DATA_STREAM (ArduCopter's groups, :data:`~gcs_bridge.telemetry.STREAM_GROUPS`),
  MAV_CMD_SET_MESSAGE_INTERVAL (µs; -1 off, 0 default), MAV_CMD_GET_MESSAGE_INTERVAL (answered by
  MESSAGE_INTERVAL), MAV_CMD_REQUEST_MESSAGE (one message now; AUTOPILOT_VERSION and HEARTBEAT too) and
  MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: command handlers the router registers with the command
  receiver (:meth:`command_handlers`).
* The canister as its own MAVLink system (vehicle sysid + 100, component USER11, like ArduPilot's
  slung-payload simulation): its GLOBAL_POSITION_INT (``load_position_hz``) puts it on a GCS map
  without overwriting the vehicle's position; SET_MESSAGE_INTERVAL addressed to it sets that rate.
  Its tension, swing, submerged fraction, fill and offset go out at 2 Hz as NAMED_VALUE_FLOATs of the
  vehicle.
* The vehicle's events (``vehicle.drain_events()``): STATUSTEXTs, MISSION_ITEM_REACHED, MISSION_CURRENT.
* TIMESYNC requests are answered with the sim clock (ns).
"""
from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge import convert as C
from gcs_bridge import telemetry as T
from gcs_bridge import winch
from gcs_bridge.identity import CAPABILITIES, FIRMWARE_HASH, FLIGHT_SW_VERSION
from mission.status import Result

log = logging.getLogger(__name__)

HEARTBEAT_INTERVAL_S = 1.0
LOAD_NAMED_VALUE_INTERVAL_S = 0.5
#: streams of hardware a vehicle may not have: name -> (the vehicle's attribute, None without it; what
#: a request for the stream is told then)
ABSENT = {"WINCH_STATUS": ("winch", "no winch fitted")}
MIN_INTERVAL_S = 0.001     # the fastest interval a SET_MESSAGE_INTERVAL may ask for
MAX_INTERVAL_S = 60.0      # the slowest: a longer one is 60 s, as ArduPilot clamps it (GCS_Common.cpp)
DUE_EPS_S = 1e-6           # a timer is due this close before its time (sums of intervals drift by ulps)


def clamp_interval(iv: float) -> float:
    """A stream interval (s; 0 = off) within [MIN_INTERVAL_S, MAX_INTERVAL_S], as ArduPilot bounds one:
    SET_MESSAGE_INTERVAL(30, 1e30 us) is a minute, so that GET_MESSAGE_INTERVAL can report it (int32 us)."""
    return 0.0 if not iv > 0 else min(max(float(iv), MIN_INTERVAL_S), MAX_INTERVAL_S)


def next_slot(now: float, interval: float) -> float:
    """The first multiple of ``interval`` after sim time ``now`` (s): every timer runs on the grid of
    its interval, so streams of related rates fall due at the same instants (one poll, one datagram)
    whenever they were started, sums of intervals never drift, and a late timer skips the slots it
    missed instead of bursting to catch up."""
    return (math.floor(now / interval + DUE_EPS_S / interval) + 1) * interval


class TelemetryStreams:
    def __init__(self, vehicle, outbox, telemetry, origin, sysid: int, default_rates_hz: dict | None = None,
                 load_position_hz: float = 5.0, max_stream_wall_hz: float = 50.0, health: dict | None = None):
        """``telemetry``: the shared :class:`gcs_bridge.snapshot.TelemetrySnapshot`; ``origin``: the
        geodetic frame of ENU; ``default_rates_hz``: stream name -> Hz (0 off) when nobody asked;
        ``health``: the vehicle's storage faults (what -> reason; SYS_STATUS's LOGGING bit)."""
        self.vehicle = vehicle
        self.health = health if health is not None else {}
        self.out = outbox
        self.telemetry = telemetry
        self.origin = origin
        self.frame = T.SnapshotFrame(origin)   # the builders' origin: one conversion per position per snapshot
        self.sysid = int(sysid)
        rates = dict(T.DEFAULT_RATES_HZ if default_rates_hz is None else default_rates_hz)
        self.default_intervals = {n: (1.0 / r if r > 0 else 0.0) for n, r in rates.items()}
        for n in T.BUILDERS:
            self.default_intervals.setdefault(n, 0.0)
        # streams of hardware the vehicle has not (no drum: no WINCH_STATUS, never scheduled)
        self.absent = frozenset(n for n, (what, _) in ABSENT.items() if getattr(vehicle, what, None) is None)
        for n in self.absent:
            self.default_intervals[n] = 0.0
        self.intervals = dict(self.default_intervals)   # name -> interval s of sim time (0 = off)
        self._next_due: dict[str, float] = {}
        self.max_stream_wall_hz = float(max_stream_wall_hz)
        self._last_emit_wall: dict[str, float] = {}
        self._next_hb = None
        self._next_load = None
        self._next_load_nv = None
        self.load_gpi_interval = 1.0 / load_position_hz if load_position_hz > 0 else 0.0
        self.load_nv_interval = LOAD_NAMED_VALUE_INTERVAL_S
        self.vibration = T.Vibration()     # filtered from every poll's snapshot
        self._wake = -math.inf    # sim time of the earliest timer (nothing is due before it)
        self._wake_wall = math.inf  # wall time a stream held back by max_stream_wall_hz may go

    def command_handlers(self) -> dict:
        """MAV_CMD id -> handler(cmd) -> Result, for the command receiver."""
        return {
            mav.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_autopilot_capabilities,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            mav.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            mav.MAV_CMD_GET_HOME_POSITION: self._cmd_get_home_position,
        }

    # ---------------------------------------------------------------------------- requests
    def on_request_data_stream(self, m, peer, wall_time: float, sim_time: float) -> None:
        sid = int(m.req_stream_id)
        rate = float(m.req_message_rate)
        iv = C.rate_hz_to_interval_s(rate) if int(m.start_stop) else 0.0
        groups = T.STREAM_GROUPS.values() if sid == mav.MAV_DATA_STREAM_ALL else [T.STREAM_GROUPS.get(sid, ())]
        for names in groups:
            for name in names:
                self._set_interval(name, iv, sim_time)

    def on_timesync(self, m, peer, wall_time: float, sim_time: float) -> None:
        if int(m.tc1) == 0:
            self.out.send(self.out.enc.timesync_encode(int(sim_time * 1e9), int(m.ts1)), peer)

    def _cmd_request_message(self, cmd) -> Result:
        msg_id = cmd.p[0]
        if not C.finite(msg_id):
            return Result.denied("Invalid message id")
        mid = int(msg_id)
        peer = cmd.peer
        if mid == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            cmd.after.append(lambda: self.send_autopilot_version(peer))
            return Result.accepted()
        if mid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            cmd.after.append(lambda: self.send_heartbeats(peer))
            return Result.accepted()
        if mid == mav.MAVLINK_MSG_ID_MESSAGE_INTERVAL:      # param2: the message asked about
            return self._message_interval(cmd.p[1], cmd)
        if mid == mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            cmd.after.append(lambda: self.send_origin(peer))
            return Result.accepted()
        name = T.NAME_BY_ID.get(mid)
        if name is None:
            return Result.unsupported("")
        if name in self.absent:
            return self._absent(name)
        cmd.after.append(lambda: self.send_stream(name, peer))
        return Result.accepted()

    @staticmethod
    def _absent(name: str) -> Result:
        """A request for a stream of hardware this vehicle has not (:data:`ABSENT`): FAILED, saying why."""
        return Result.failed(f"{name}: not available on this vehicle ({ABSENT[name][1]})")

    def _cmd_autopilot_capabilities(self, cmd) -> Result:
        peer = cmd.peer
        cmd.after.append(lambda: self.send_autopilot_version(peer))
        return Result.accepted()

    def _cmd_set_message_interval(self, cmd) -> Result:
        msg_id, interval_us = cmd.p[0], cmd.p[1]
        if not C.finite(msg_id):
            return Result.denied("Invalid message id")
        if not C.finite(interval_us):
            return Result.denied("SET_MESSAGE_INTERVAL: param2 (interval) is not a number")
        name = T.NAME_BY_ID.get(int(msg_id))
        if name is None:
            return Result.unsupported(f"Message {int(msg_id)} not streamable")
        if name in self.absent:
            return self._absent(name)
        iv = C.interval_us_to_s(interval_us)
        if iv is None:
            iv = self.default_intervals.get(name, 0.0)
        self._set_interval(name, iv, cmd.sim_time)
        return Result.accepted()

    def _cmd_get_message_interval(self, cmd) -> Result:
        return self._message_interval(cmd.p[0], cmd)

    def _message_interval(self, p0, cmd) -> Result:
        """MESSAGE_INTERVAL of the message ``p0`` after the ACK (GET_MESSAGE_INTERVAL, REQUEST_MESSAGE 244)."""
        name = T.NAME_BY_ID.get(int(p0)) if C.finite(p0) else None
        if name is None:
            return Result.unsupported(f"Message {p0:g} not available")
        iv = self.intervals.get(name, 0.0)
        us = -1 if iv <= 0 else int(iv * 1e6)
        peer = cmd.peer
        cmd.after.append(lambda: self.out.send(self.out.enc.message_interval_encode(int(p0), us), peer))
        return Result.accepted()

    def _cmd_get_home_position(self, cmd) -> Result:
        """MAV_CMD_GET_HOME_POSITION: HOME_POSITION and GPS_GLOBAL_ORIGIN after the ACK, as ArduPilot
        (home is always set here: it is the take-off point, or the EKF origin before one)."""
        peer = cmd.peer
        cmd.after.append(lambda: (self.send_stream("HOME_POSITION", peer), self.send_origin(peer)))
        return Result.accepted()

    def send_origin(self, peer) -> None:
        """GPS_GLOBAL_ORIGIN: the EKF origin (degE7, mm AMSL)."""
        o = self.origin
        self.out.send(self.out.enc.gps_global_origin_encode(C.deg_to_e7(o.lat0), C.deg_to_e7(o.lon0),
                                                            C.m_to_mm(o.alt0)), peer)

    def load_command(self, cmd) -> Result:
        """Commands to the canister's system: only SET_MESSAGE_INTERVAL of its position."""
        if (cmd.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL and not cmd.frame
                and C.finite(cmd.p[0], cmd.p[1]) and int(cmd.p[0]) == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            iv = C.interval_us_to_s(cmd.p[1])
            self.load_gpi_interval = 0.0 if iv is None else clamp_interval(iv)
            self._next_load = None
            self._wake = -math.inf
            return Result.accepted()
        return Result.unsupported("")

    def _set_interval(self, name: str, iv: float, sim_time: float) -> None:
        if name in self.absent:
            return
        iv = clamp_interval(iv)
        self.intervals[name] = iv
        if iv > 0:
            self._next_due[name] = float(sim_time)  # start now
        else:
            self._next_due.pop(name, None)
        self._wake = -math.inf

    # ----------------------------------------------------------------------------- sending
    def send_autopilot_version(self, peer) -> None:
        """As ArduPilot SITL: capabilities, flight_sw_version 4.5.7 official, the firmware hash as 8 ASCII
        characters in flight_custom_version, no middleware/OS versions, board/vendor/product 0."""
        uid = (0x534C554E470000 << 8) | self.sysid  # "SLUNG" + sysid
        self.out.send(self.out.enc.autopilot_version_encode(
            CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, list(FIRMWARE_HASH.encode("ascii")), [0] * 8, [0] * 8,
            0, 0, uid), peer)

    def send_heartbeats(self, peer) -> None:
        """The vehicle's HEARTBEAT (if its telemetry is available), the winch component's (while the
        vehicle has a winch) and the canister's."""
        tel = self.telemetry.get()
        if tel is not None:
            self.out.send(T.heartbeat(self.out.enc, tel), peer)
            if tel.winch is not None:        # the winch component (gcs_bridge.winch), while there is one
                self.out.send(winch.heartbeat(self.out.winch_enc), peer, self.out.winch_enc)
        self.out.send(T.load_heartbeat(self.out.load_enc), peer, self.out.load_enc)

    def send_stream(self, name: str, peer) -> None:
        tel = self.telemetry.get()
        if tel is None:
            return
        if name == "SYS_STATUS":   # the storage health is the bridge's to report, not in Telemetry
            self.out.send(T.sys_status(self.out.enc, tel, storage_ok=not self.health), peer)
            return
        if name == "VIBRATION":
            self.out.send(T.vibration(self.out.enc, tel, self.vibration), peer)
            return
        builder, _ = T.BUILDERS[name]
        msg = builder(self.out.enc, tel, self.frame.at(tel), self.vehicle.params, self.out.wall_time)
        if msg is not None:          # (None: nothing to say now, e.g. no compass calibration)
            self.out.send(msg, peer)

    def send_mission_current(self, peer) -> None:
        """MISSION_CURRENT from a fresh snapshot (the item in force has just changed)."""
        self.telemetry.invalidate()
        self.send_stream("MISSION_CURRENT", peer)

    def _events(self) -> None:
        try:
            events = self.vehicle.drain_events()
        except Exception as e:
            self.out.stats["handler_errors"] += 1
            log.warning("vehicle.drain_events() failed: %s", e)
            return
        beat = False
        for ev in events:
            k = ev.kind
            if k == "statustext":
                self.out.statustext(ev.text, max(0, min(7, int(ev.severity))))
            elif k == "item_reached" and ev.seq >= 0:
                self.out.send(self.out.enc.mission_item_reached_encode(min(ev.seq, C.UINT16_MAX)))
            elif k == "mission_current":
                self.send_stream("MISSION_CURRENT", None)
            elif k in ("mode", "armed", "disarmed"):
                beat = True
                if ev.text:
                    self.out.statustext(ev.text, max(0, min(7, int(ev.severity))))
        if beat:
            self.send_heartbeats(None)  # confirm mode / arming at once

    # ------------------------------------------------------------------------------ timers
    def reschedule(self) -> None:
        """The sim clock went backwards (a restart): every schedule starts again."""
        self._next_due.clear()
        self._next_hb = self._next_load = self._next_load_nv = None
        self._wake = -math.inf

    def _due(self, attr: str, interval: float, now: float) -> bool:
        """True (and the next time scheduled) when the timer ``attr`` is due at sim time ``now``."""
        nxt = getattr(self, attr)
        if nxt is None or now >= nxt - DUE_EPS_S:
            setattr(self, attr, next_slot(now, interval))
            return True
        return False

    def poll(self, wall_time: float, sim_time: float) -> None:
        """The vehicle's events, then every timer due at ``sim_time`` (nothing at all, not even a
        telemetry snapshot, while none is due)."""
        now = float(sim_time)
        self._events()
        if now < self._wake - DUE_EPS_S and wall_time < self._wake_wall:
            return
        if self._due("_next_hb", HEARTBEAT_INTERVAL_S, now):
            self.send_heartbeats(None)
        self._wake_wall = math.inf
        self._wake = self._timers(wall_time, now)

    def release_wall_caps(self) -> None:
        """Forget when each stream last went out (the pace changed): the next poll sends every stream
        that is due in sim time, so that a client sees the vehicle's time at once (flat out, the
        wall-rate cap can hold the streams back by seconds of sim time)."""
        self._last_emit_wall.clear()
        self._wake_wall = -math.inf

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s) of the next poll with work: the earliest stream or heartbeat timer (sim),
        a stream held back by the wall-rate limit (wall). The vehicle's events are sent at the next
        poll whenever it is."""
        return self._wake, self._wake_wall

    def _timers(self, wall_time: float, now: float) -> float:
        """Send the streams due at sim time ``now``; the sim time of the next timer."""
        tel = self.telemetry.get()
        if tel is None:
            return -math.inf
        self.vibration.update(tel)
        wake = self._next_hb
        for name, iv in self.intervals.items():
            if iv <= 0:
                continue
            nxt = self._next_due.get(name)
            if nxt is None or now >= nxt - DUE_EPS_S:
                min_gap = 0.9 * min(1.0 / self.max_stream_wall_hz, iv)  # never below the asked rate
                last = self._last_emit_wall.get(name, -1e18)
                if wall_time - last < min_gap:
                    # still due: at the next poll after the gap (wall)
                    self._wake_wall = min(self._wake_wall, last + min_gap)
                    wake = min(wake, now)
                    continue
                nxt = self._next_due[name] = next_slot(now, iv)
                self._last_emit_wall[name] = wall_time
                self.send_stream(name, None)
            if nxt < wake:
                wake = nxt
        if self.load_gpi_interval > 0:
            if self._due("_next_load", self.load_gpi_interval, now):
                self.out.send(T.load_global_position_int(self.out.load_enc, tel, self.frame.at(tel)), None,
                              self.out.load_enc)
            wake = min(wake, self._next_load)
        if self._due("_next_load_nv", self.load_nv_interval, now):
            for msg in T.load_named_values(self.out.enc, tel):
                self.out.send(msg, None, self.out.enc)
        return min(wake, self._next_load_nv)
