"""The sans-IO MAVLink protocol core: bytes and clocks in, bytes out. No sockets, no wall clock.

``MavlinkCore.receive(data, peer, wall_time, sim_time)`` feeds raw bytes from one peer (any hashable
id the adapter chooses); ``MavlinkCore.poll(wall_time, sim_time)`` returns ``[(peer | None, frame)]``
to send (None = every known peer / output). One MAVLink frame per entry.

Two clocks (see docs/mavlink.md):
* ``sim_time`` (vehicle seconds) drives HEARTBEAT (1 Hz) and every telemetry stream rate, exactly as
  a SITL autopilot's scheduler does, so at speed-up the streams speed up too (but a message is never
  emitted more than once per poll, nor more than ``max_stream_wall_hz`` times per wall second).
* ``wall_time`` drives what a real GCS measures with its own clock: the GCS-heartbeat-loss timeout
  (FS_GCS_TIMEOUT wall seconds) and the mission/param protocol retries and pacing.

Bad input never raises out of here: unparsable bytes, bad CRC, unknown ids, unsigned frames when
signing is on, NaN or out-of-range fields are dropped or NACKed and counted in :attr:`stats`.
"""
from __future__ import annotations

import logging
import math
from collections import OrderedDict

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import MODES_BY_NUMBER
from autopilot.interface import PositionTarget
from mission.status import Result
from gcs_bridge import convert as C
from gcs_bridge import telemetry as T
from gcs_bridge.ftp import FtpServer
from gcs_bridge.mission_server import MissionServer
from gcs_bridge.params_server import ParamServer

log = logging.getLogger(__name__)

LOAD_COMPID = mav.MAV_COMP_ID_USER11  # the canister's component (as ArduPilot's SIM_SlungPayload)
LOAD_SYSID_OFFSET = 100              # the canister's own system id: vehicle sysid + 100
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | mav.FIRMWARE_VERSION_TYPE_OFFICIAL
VERSION_TEXT = "ArduCopter V4.5.7 (slung-sitl)"
CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_FTP)
SIGNING_EPOCH = 1420070400  # 2015-01-01 in Unix seconds
FORCE_MAGIC = 21196
MAX_PEERS = 64

RESULT_CODES = {
    "accepted": mav.MAV_RESULT_ACCEPTED,
    "temporarily_rejected": mav.MAV_RESULT_TEMPORARILY_REJECTED,
    "denied": mav.MAV_RESULT_DENIED,
    "unsupported": mav.MAV_RESULT_UNSUPPORTED,
    "failed": mav.MAV_RESULT_FAILED,
    "in_progress": mav.MAV_RESULT_IN_PROGRESS,
}
# the only frames a GCS may send unsigned while signing is on (as ArduPilot)
UNSIGNED_OK = frozenset({mav.MAVLINK_MSG_ID_RADIO_STATUS})

_TM = mav  # type_mask bits
POS_IGNORE = _TM.POSITION_TARGET_TYPEMASK_X_IGNORE | _TM.POSITION_TARGET_TYPEMASK_Y_IGNORE \
    | _TM.POSITION_TARGET_TYPEMASK_Z_IGNORE
VEL_IGNORE = _TM.POSITION_TARGET_TYPEMASK_VX_IGNORE | _TM.POSITION_TARGET_TYPEMASK_VY_IGNORE \
    | _TM.POSITION_TARGET_TYPEMASK_VZ_IGNORE


class _Sink:
    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, b) -> None:
        self.frames.append(bytes(b))


class _Peer:
    def __init__(self, key, signing_key):
        self.key = key
        self.parser = mav.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        if signing_key is not None:
            self.parser.signing.secret_key = signing_key
            self.parser.signing.allow_unsigned_callback = lambda _m, msg_id: msg_id in UNSIGNED_OK
        self.last_wall = 0.0
        self.gcs_sysids: set[int] = set()


class _Cmd:
    """COMMAND_LONG and COMMAND_INT in one shape: params 1..7 (5..7 as floats), plus frame and
    whether x/y are degE7 ints (COMMAND_INT)."""

    def __init__(self, msg, is_int: bool):
        self.command = int(msg.command)
        self.is_int = is_int
        self.p = [float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)]
        if is_int:
            self.frame = int(msg.frame)
            self.x, self.y, self.z = int(msg.x), int(msg.y), float(msg.z)
            self.p += [float(self.x), float(self.y), self.z]
            self.confirmation = 0
        else:
            self.frame = None  # COMMAND_LONG carries no frame: each command says which it implies
            self.p += [float(msg.param5), float(msg.param6), float(msg.param7)]
            self.confirmation = int(msg.confirmation)

    def lat_lon_alt(self) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m) of a position command; NaN where not given."""
        if self.is_int:
            lat = C.e7_to_deg(self.x) if self.x not in (0, C.INT32_MAX) else math.nan
            lon = C.e7_to_deg(self.y) if self.y not in (0, C.INT32_MAX) else math.nan
            return lat, lon, self.z
        lat, lon = self.p[4], self.p[5]
        if lat == 0 and lon == 0:
            lat = lon = math.nan
        return lat, lon, self.p[6]


class MavlinkCore:
    def __init__(self, vehicle, sysid: int, compid: int = 1, origin=None, signing_key: bytes | None = None,
                 load_compid: int = LOAD_COMPID, frame_sink=None, param_rate_hz: float = 1000.0,
                 default_rates_hz: dict | None = None, load_position_hz: float = 5.0,
                 load_sysid: int | None = None):
        if origin is None:
            origin = vehicle.origin
        self.vehicle = vehicle
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.load_compid = int(load_compid)
        self.load_sysid = int(load_sysid) if load_sysid is not None else (self.sysid + LOAD_SYSID_OFFSET - 1) % 255 + 1
        self.origin = origin
        self.signing_key = bytes(signing_key) if signing_key is not None else None
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("signing key must be 32 bytes")
        self.frame_sink = frame_sink
        self._sink = _Sink()
        self.enc = mav.MAVLink(self._sink, self.sysid, self.compid)
        self.load_enc = mav.MAVLink(self._sink, self.load_sysid, self.load_compid)
        for e in (self.enc, self.load_enc):
            if self.signing_key is not None:
                e.signing.secret_key = self.signing_key
                e.signing.sign_outgoing = True
                e.signing.link_id = 0
        self.peers: OrderedDict = OrderedDict()
        self._out: list[tuple[object, bytes]] = []
        self.wall_time = 0.0
        self.sim_time = 0.0
        self.stats = {"rx_frames": 0, "rx_bad": 0, "rx_unknown": 0, "rx_rejected_signature": 0,
                      "handler_errors": 0, "tx_frames": 0, "parse_errors": 0}
        self.params = ParamServer(vehicle.params, self._queue, self.statustext, rate_hz=param_rate_hz)
        self.missions = MissionServer(vehicle, self._queue, self.statustext)
        self.ftp = FtpServer(vehicle.params, self._queue)
        # telemetry streams (sim time): name -> interval s (0 = off)
        rates = dict(T.DEFAULT_RATES_HZ if default_rates_hz is None else default_rates_hz)
        self.default_intervals = {n: (1.0 / r if r > 0 else 0.0) for n, r in rates.items()}
        for n in T.BUILDERS:
            self.default_intervals.setdefault(n, 0.0)
        self.intervals = dict(self.default_intervals)
        self._next_due: dict[str, float] = {}
        # at high speed-up, no stream exceeds this many messages per *wall* second (a GCS must keep up)
        self.max_stream_wall_hz = 50.0
        self._last_emit_wall: dict[str, float] = {}
        self._next_hb = None
        self._next_load = None
        self._next_load_nv = None
        # The canister is its own MAVLink system (vehicle sysid + 100, component USER11, like
        # ArduPilot's slung-payload simulation): its GLOBAL_POSITION_INT puts it on a GCS map without
        # overwriting the vehicle's position (pymavlink/MAVProxy file messages per system id).
        # Its tension, swing, submerged fraction and fill go out as NAMED_VALUE_FLOATs of the vehicle.
        self.load_gpi_interval = 1.0 / load_position_hz if load_position_hz > 0 else 0.0
        self.load_nv_interval = 0.5
        # GCS link (wall time)
        self._gcs_last_wall: float | None = None
        self._gcs_lost = False
        # command dedupe of retries with confirmation > 0: (peer, command) -> (wall, result)
        self._last_ack: dict = {}
        self._statustext_id = 0
        self._tel = None

    # ================================================================== sending primitives
    def _sign_clock(self) -> None:
        if self.signing_key is None:
            return
        ts = int((self.wall_time - SIGNING_EPOCH) * 1e5)
        for e in (self.enc, self.load_enc):
            if ts > e.signing.timestamp:
                e.signing.timestamp = ts

    def _queue(self, msg, peer=None, enc=None) -> None:
        enc = enc or self.enc
        self._sign_clock()
        try:
            enc.send(msg)
        except Exception as e:  # a value that does not fit its field: drop the message, not the link
            self.stats["handler_errors"] += 1
            log.warning("could not encode %s: %s", msg.get_type(), e)
            self._sink.frames.clear()
            return
        for f in self._sink.frames:
            self._out.append((peer, f))
            self.stats["tx_frames"] += 1
            if self.frame_sink is not None:
                try:
                    self.frame_sink(self.wall_time, f)
                except Exception:  # logging must never break the link
                    pass
        self._sink.frames.clear()

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO, peer=None, enc=None) -> None:
        chunks = C.split_statustext(str(text))
        sid = 0
        if len(chunks) > 1:
            self._statustext_id = (self._statustext_id % 65535) + 1
            sid = self._statustext_id
        for i, chunk in enumerate(chunks):
            self._queue(self.enc.statustext_encode(int(severity), chunk.encode("ascii"), sid, i), peer, enc)

    # ==================================================================== input
    def _peer(self, key) -> _Peer:
        p = self.peers.get(key)
        if p is None:
            p = _Peer(key, self.signing_key)
            self.peers[key] = p
            while len(self.peers) > MAX_PEERS:
                self.peers.popitem(last=False)
        else:
            self.peers.move_to_end(key)
        return p

    def receive(self, data: bytes, peer, wall_time: float, sim_time: float, stream: bool = False) -> None:
        """Feed bytes received from ``peer``. Never raises.

        ``stream=False`` (UDP): ``data`` is one datagram, which holds whole frames only, so an
        incomplete frame left from an earlier datagram is discarded first (garbage cannot swallow
        the next good frame). ``stream=True`` (TCP): bytes continue the previous ones."""
        self.wall_time = float(wall_time)
        self.sim_time = float(sim_time)
        try:
            p = self._peer(peer)
            p.last_wall = self.wall_time
            if not stream and p.parser.buf_len() > 0:
                p.parser.buf = bytearray()
                p.parser.buf_index = 0
                p.parser.expected_length = mav.HEADER_LEN_V1 + 2
            before = p.parser.signing.reject_count
            msgs = p.parser.parse_buffer(bytes(data)) or []
            self.stats["rx_rejected_signature"] += p.parser.signing.reject_count - before
        except Exception as e:  # pymavlink should not raise with robust parsing; be sure anyway
            self.stats["parse_errors"] += 1
            log.debug("parse error from %r: %s", peer, e)
            try:
                self.peers.pop(peer, None)
            except Exception:
                pass
            return
        for m in msgs:
            try:
                t = m.get_type()
                if t == "BAD_DATA":
                    self.stats["rx_bad"] += 1
                    continue
                if t.startswith("UNKNOWN"):
                    self.stats["rx_unknown"] += 1
                    continue
                self.stats["rx_frames"] += 1
                if self.frame_sink is not None:
                    try:
                        self.frame_sink(self.wall_time, bytes(m.get_msgbuf()))
                    except Exception:
                        pass
                if (m.get_srcSystem(), m.get_srcComponent()) in ((self.sysid, self.compid),
                                                                 (self.load_sysid, self.load_compid)):
                    continue  # our own frames echoed back
                self._handle(m, p)
            except Exception as e:
                self.stats["handler_errors"] += 1
                log.warning("error handling %s from %r: %s", getattr(m, "get_type", lambda: "?")(), peer, e,
                            exc_info=log.isEnabledFor(logging.DEBUG))

    def _for_us(self, msg, comp_field: str = "target_component") -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, comp_field, 0)
        return ts in (0, self.sysid) and tc in (0, self.compid)

    def _handle(self, m, p: _Peer) -> None:
        t = m.get_type()
        peer = p.key
        if t == "HEARTBEAT":
            if m.type == mav.MAV_TYPE_GCS:
                sysid = m.get_srcSystem()
                if sysid not in p.gcs_sysids:
                    p.gcs_sysids.add(sysid)
                    self.statustext(VERSION_TEXT, mav.MAV_SEVERITY_INFO, peer)
                self._gcs_last_wall = self.wall_time
                self._gcs_lost = False
                self.vehicle.gcs_heartbeat(sysid)
            return
        if t == "PARAM_REQUEST_LIST":
            if self._for_us(m):
                self.params.request_list(peer)
        elif t == "PARAM_REQUEST_READ":
            if self._for_us(m):
                self.params.request_read(self.enc, m, peer)
        elif t == "PARAM_SET":
            if self._for_us(m):
                self.params.set(self.enc, m, peer)
        elif t in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(m, p, t == "COMMAND_INT")
        elif t == "SET_MODE":
            if m.target_system == self.sysid:
                res = self._set_mode_number(m.base_mode, m.custom_mode)
                self._ack_result(mav.MAVLINK_MSG_ID_SET_MODE, res, m, peer)
        elif t == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_us(m):
                self._on_target_local(m, peer)
        elif t == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._for_us(m):
                self._on_target_global(m, peer)
        elif t == "MISSION_COUNT":
            if self._for_us(m):
                self.missions.on_count(self.enc, m, peer, self.wall_time)
        elif t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            if self._for_us(m):
                self.missions.on_item(self.enc, m, peer, self.wall_time, t == "MISSION_ITEM_INT")
        elif t == "MISSION_REQUEST_LIST":
            if self._for_us(m):
                self.missions.on_request_list(self.enc, m, peer)
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if self._for_us(m):
                self.missions.on_request(self.enc, m, peer, t == "MISSION_REQUEST_INT")
        elif t == "MISSION_ACK":
            if self._for_us(m):
                self.missions.on_ack(m, peer)
        elif t == "MISSION_CLEAR_ALL":
            if self._for_us(m):
                self.missions.on_clear_all(self.enc, m, peer)
        elif t == "MISSION_SET_CURRENT":
            if self._for_us(m):
                res = self.vehicle.set_mission_current(int(m.seq))
                if not res.ok and res.reason:
                    self.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer)
                self._send_mission_current(peer)
        elif t == "REQUEST_DATA_STREAM":
            if self._for_us(m):
                self._on_request_data_stream(m)
        elif t == "FILE_TRANSFER_PROTOCOL":
            if self._for_us(m) and getattr(m, "target_network", 0) == 0:
                self.ftp.handle(self.enc, m, peer)
        elif t == "TIMESYNC":
            if int(m.tc1) == 0:
                self._queue(self.enc.timesync_encode(int(self.sim_time * 1e9), int(m.ts1)), peer)
        # everything else (GCS telemetry, RADIO_STATUS, SYSTEM_TIME, ...) is ignored

    # ================================================================== commands
    def _ack(self, command: int, result: int, m, peer, progress: int = 0) -> None:
        enc = self.load_enc if getattr(m, "target_system", 0) == self.load_sysid and \
            self.load_sysid != self.sysid else self.enc
        self._queue(enc.command_ack_encode(int(command), int(result), progress, 0,
                                           m.get_srcSystem(), m.get_srcComponent()), peer, enc)

    def _ack_result(self, command: int, res: Result, m, peer) -> int:
        code = RESULT_CODES.get(res.code, mav.MAV_RESULT_FAILED)
        if res.ok:
            code = mav.MAV_RESULT_ACCEPTED if res.code != "in_progress" else mav.MAV_RESULT_IN_PROGRESS
        elif code == mav.MAV_RESULT_ACCEPTED:
            code = mav.MAV_RESULT_FAILED
        if not res.ok and res.reason:
            self.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer)
        self._ack(command, code, m, peer)
        return code

    def _on_command(self, m, p: _Peer, is_int: bool) -> None:
        peer = p.key
        if m.target_system == self.load_sysid and m.target_system != self.sysid:
            if m.target_component in (0, self.load_compid):
                self._ack(m.command, self._load_command(m), m, peer)
            return
        if m.target_system not in (0, self.sysid):
            return
        tc = m.target_component
        if tc not in (0, self.compid):
            return
        cmd = _Cmd(m, is_int)
        key = (peer, m.get_srcSystem(), cmd.command)
        if cmd.confirmation > 0:
            prev = self._last_ack.get(key)
            if prev is not None and self.wall_time - prev[0] < 5.0:
                # a retry of a command we already executed (our ACK was lost): repeat the answer
                self._ack(cmd.command, prev[1], m, peer)
                return
        after: list = []
        try:
            res = self._dispatch(cmd, m, peer, after)
        except Exception as e:
            log.warning("command %d failed: %s", cmd.command, e, exc_info=log.isEnabledFor(logging.DEBUG))
            self.stats["handler_errors"] += 1
            res = Result.failed(f"command {cmd.command}: internal error")
        code = self._ack_result(cmd.command, res, m, peer)
        self._last_ack[key] = (self.wall_time, code)
        if len(self._last_ack) > 256:
            self._last_ack.pop(next(iter(self._last_ack)))
        for fn in after:
            fn()

    def _load_command(self, m) -> int:
        """Commands to the canister component: only SET_MESSAGE_INTERVAL of its position."""
        if (int(m.command) == mav.MAV_CMD_SET_MESSAGE_INTERVAL and not getattr(m, "frame", None)
                and C.finite(m.param1, m.param2) and int(m.param1) == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            iv = C.interval_us_to_s(m.param2)
            self.load_gpi_interval = 0.0 if iv is None else (max(iv, 0.001) if iv > 0 else 0.0)
            self._next_load = None
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_UNSUPPORTED

    def _set_mode_number(self, base_mode, custom_mode) -> Result:
        if not C.finite(base_mode, custom_mode):
            return Result.denied("Invalid mode")
        if not (int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return Result.unsupported("Only custom modes are supported")
        number = int(custom_mode)
        mode = MODES_BY_NUMBER.get(number)
        if mode is None:
            return Result.denied(f"Mode {number} not available")
        return self.vehicle.set_mode(mode)

    def _dispatch(self, cmd: _Cmd, m, peer, after: list) -> Result:
        c = cmd.command
        p = cmd.p
        v = self.vehicle
        if c == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            force = C.finite(p[1]) and int(p[1]) == FORCE_MAGIC
            if p[0] == 1.0:
                return v.arm(force=force)
            if p[0] == 0.0:
                return v.disarm(force=force)
            return Result.unsupported("param1 must be 0 or 1")
        if c == mav.MAV_CMD_DO_SET_MODE:
            return self._set_mode_number(p[0], p[1])
        if c == mav.MAV_CMD_NAV_TAKEOFF:
            alt = p[6]
            if not C.finite(alt) or alt <= 0:
                alt = C.cm_to_m(v.params.get("PILOT_TKOFF_ALT", 250))
            return v.takeoff(float(alt))
        if c == mav.MAV_CMD_NAV_LAND:
            return v.land()
        if c == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return v.rtl()
        if c == mav.MAV_CMD_MISSION_START:
            first = int(p[0]) if C.finite(p[0]) and p[0] >= 0 else 0
            last = int(p[1]) if C.finite(p[1]) and p[1] >= 0 else 0
            return v.mission_start(first, last)
        if c == mav.MAV_CMD_DO_SET_MISSION_CURRENT:
            if not C.finite(p[0]) or p[0] < 0:
                return Result.denied("Invalid mission item")
            res = v.set_mission_current(int(p[0]))
            after.append(lambda: self._send_mission_current(None))
            return res
        if c == mav.MAV_CMD_DO_SET_HOME:
            if p[0] == 1.0:
                return v.set_home(None)
            enu = self._cmd_position(cmd, long_frame=mav.MAV_FRAME_GLOBAL)  # spec: altitude AMSL
            if enu is None:
                return Result.denied("Invalid home position")
            return v.set_home(enu)
        if c == mav.MAV_CMD_DO_CHANGE_SPEED:
            speed = p[1]
            if not C.finite(speed):
                return Result.denied("Invalid speed")
            if speed > 0:
                return v.set_speed(float(speed))
            if speed == -2:
                return v.set_speed(C.cm_to_m(v.params.get("WPNAV_SPEED", 300)))
            return Result.accepted()
        if c == mav.MAV_CMD_DO_REPOSITION:
            enu = self._cmd_position(cmd, long_frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, allow_current=True)
            if enu is None:
                return Result.denied("Invalid reposition target")
            yaw = None
            if C.finite(p[3]):
                yaw = C.yaw_ned_to_enu(C.deg_to_rad(p[3]))
            return v.reposition(enu, yaw)
        if c == mav.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(p[0], peer, after)
        if c == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            after.append(lambda: self._send_autopilot_version(peer))
            return Result.accepted()
        if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_message_interval(p[0], p[1])
        if c == mav.MAV_CMD_GET_MESSAGE_INTERVAL:
            name = T.NAME_BY_ID.get(int(p[0])) if C.finite(p[0]) else None
            if name is None:
                return Result.unsupported(f"Message {p[0]:g} not available")
            iv = self.intervals.get(name, 0.0)
            us = -1 if iv <= 0 else int(iv * 1e6)
            after.append(lambda: self._queue(self.enc.message_interval_encode(int(p[0]), us), peer))
            return Result.accepted()
        return Result.unsupported("")

    def _cmd_position(self, cmd: _Cmd, long_frame: int, allow_current: bool = False):
        """ENU position of a global-position command, or None when invalid. COMMAND_LONG's
        param5/6 are float32 degrees (~0.2 m resolution); COMMAND_INT's degE7 are exact."""
        lat, lon, alt = cmd.lat_lon_alt()
        tel = self._telemetry()
        frame = long_frame if cmd.frame is None else cmd.frame
        frame = C.INT_FRAME_TO_PLAIN.get(frame, frame)
        if frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT):
            return None
        have_ll = C.finite(lat, lon)
        if have_ll and not C.valid_lat_lon(lat, lon):
            return None
        if not have_ll and not allow_current:
            return None
        if tel is None:
            return None
        if have_ll:
            e, n, _ = self.origin.to_enu(lat, lon, self.origin.alt0)
        else:
            e, n = tel.pos_enu[0], tel.pos_enu[1]
        if not C.finite(alt):
            if not allow_current:
                return None
            u = tel.pos_enu[2]
        elif frame == mav.MAV_FRAME_GLOBAL:
            u = float(alt) - self.origin.alt0
        else:
            u = tel.home_enu[2] + float(alt)
        return (float(e), float(n), float(u))

    def _request_message(self, msg_id, peer, after: list) -> Result:
        if not C.finite(msg_id):
            return Result.denied("Invalid message id")
        mid = int(msg_id)
        if mid == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            after.append(lambda: self._send_autopilot_version(peer))
            return Result.accepted()
        if mid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            after.append(lambda: self._send_heartbeats(peer))
            return Result.accepted()
        name = T.NAME_BY_ID.get(mid)
        if name is None:
            return Result.unsupported("")
        after.append(lambda: self._send_stream(name, peer))
        return Result.accepted()

    def _set_message_interval(self, msg_id, interval_us) -> Result:
        if not C.finite(msg_id):
            return Result.denied("Invalid message id")
        name = T.NAME_BY_ID.get(int(msg_id))
        if name is None:
            return Result.unsupported(f"Message {int(msg_id)} not streamable")
        iv = C.interval_us_to_s(interval_us)
        if iv is None:
            iv = self.default_intervals.get(name, 0.0)
        elif iv > 0:
            iv = max(iv, 0.001)
        self._set_interval(name, iv)
        return Result.accepted()

    def _set_interval(self, name: str, iv: float) -> None:
        self.intervals[name] = float(iv)
        if iv > 0:
            self._next_due[name] = self.sim_time  # start now
        else:
            self._next_due.pop(name, None)

    def _on_request_data_stream(self, m) -> None:
        sid = int(m.req_stream_id)
        rate = float(m.req_message_rate)
        iv = C.rate_hz_to_interval_s(rate) if int(m.start_stop) else 0.0
        groups = T.STREAM_GROUPS.values() if sid == mav.MAV_DATA_STREAM_ALL else [T.STREAM_GROUPS.get(sid, ())]
        for names in groups:
            for name in names:
                self._set_interval(name, iv)

    # ============================================================= guided targets
    def _on_target_local(self, m, peer) -> None:
        mask = int(m.type_mask)
        frame = int(m.coordinate_frame)
        tel = self._telemetry()
        if tel is None:
            return
        pos = vel = None
        yaw_ned_now = C.yaw_enu_to_ned(tel.euler[2])
        body = frame in (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED, mav.MAV_FRAME_BODY_FRD)
        if frame not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED) and not body:
            return
        if not mask & POS_IGNORE:
            if not C.finite(m.x, m.y, m.z):
                return
            x, y, z = float(m.x), float(m.y), float(m.z)
            if body:
                x, y = C.body_xy_to_ned(x, y, yaw_ned_now)
            enu = C.ned_to_enu((x, y, z))
            if frame != mav.MAV_FRAME_LOCAL_NED:
                enu = tuple(a + b for a, b in zip(enu, tel.pos_enu))
            pos = C.as_tuple3(enu)
        elif (mask & POS_IGNORE) != POS_IGNORE:
            return  # partial position masks are not supported (ArduPilot ignores them too)
        if not mask & VEL_IGNORE:
            if not C.finite(m.vx, m.vy, m.vz):
                return
            vx, vy = float(m.vx), float(m.vy)
            if body:
                vx, vy = C.body_xy_to_ned(vx, vy, yaw_ned_now)
            vel = C.ned_to_enu((vx, vy, float(m.vz)))
        elif (mask & VEL_IGNORE) != VEL_IGNORE:
            return
        self._apply_target(pos, vel, mask, m.yaw, m.yaw_rate, peer)

    def _on_target_global(self, m, peer) -> None:
        mask = int(m.type_mask)
        frame = C.INT_FRAME_TO_PLAIN.get(int(m.coordinate_frame), int(m.coordinate_frame))
        tel = self._telemetry()
        if tel is None or frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT):
            return
        pos = vel = None
        if not mask & POS_IGNORE:
            lat, lon, alt = C.e7_to_deg(m.lat_int), C.e7_to_deg(m.lon_int), float(m.alt)
            if not C.valid_lat_lon(lat, lon) or not C.finite(alt):
                return
            e, n, _ = self.origin.to_enu(lat, lon, self.origin.alt0)
            u = alt - self.origin.alt0 if frame == mav.MAV_FRAME_GLOBAL else tel.home_enu[2] + alt
            pos = (float(e), float(n), float(u))
        elif (mask & POS_IGNORE) != POS_IGNORE:
            return
        if not mask & VEL_IGNORE:
            if not C.finite(m.vx, m.vy, m.vz):
                return
            vel = C.ned_to_enu((m.vx, m.vy, m.vz))
        elif (mask & VEL_IGNORE) != VEL_IGNORE:
            return
        self._apply_target(pos, vel, mask, m.yaw, m.yaw_rate, peer)

    def _apply_target(self, pos, vel, mask, yaw, yaw_rate, peer) -> None:
        psi = None
        rate = None
        if not mask & mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE and C.finite(yaw):
            psi = C.yaw_ned_to_enu(float(yaw))
        if not mask & mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE and C.finite(yaw_rate):
            rate = C.yaw_rate_ned_to_enu(float(yaw_rate))
        if pos is None and vel is None and psi is None and rate is None:
            return
        res = self.vehicle.set_position_target(PositionTarget(pos_enu=pos, vel_enu=vel, yaw=psi, yaw_rate=rate))
        if not res.ok and res.reason:
            self.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer)

    # ==================================================================== output
    def _telemetry(self):
        if self._tel is None:
            try:
                self._tel = self.vehicle.telemetry()
            except Exception as e:
                self.stats["handler_errors"] += 1
                log.warning("vehicle.telemetry() failed: %s", e)
                return None
        return self._tel

    def _send_autopilot_version(self, peer) -> None:
        uid = (0x534C554E470000 << 8) | self.sysid  # "SLUNG" + sysid
        self._queue(self.enc.autopilot_version_encode(
            CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, list(b"slungsit"), [0] * 8, [0] * 8, 0, 0, uid), peer)

    def _send_heartbeats(self, peer) -> None:
        tel = self._telemetry()
        if tel is not None:
            self._queue(T.heartbeat(self.enc, tel), peer)
        self._queue(T.load_heartbeat(self.load_enc), peer, self.load_enc)

    def _send_stream(self, name: str, peer) -> None:
        tel = self._telemetry()
        if tel is None:
            return
        builder, _ = T.BUILDERS[name]
        self._queue(builder(self.enc, tel, self.origin, self.vehicle.params, self.wall_time), peer)

    def _send_mission_current(self, peer) -> None:
        self._tel = None
        self._send_stream("MISSION_CURRENT", peer)

    def _events(self) -> None:
        try:
            events = self.vehicle.drain_events()
        except Exception as e:
            self.stats["handler_errors"] += 1
            log.warning("vehicle.drain_events() failed: %s", e)
            return
        beat = False
        for ev in events:
            k = ev.kind
            if k == "statustext":
                self.statustext(ev.text, max(0, min(7, int(ev.severity))))
            elif k == "item_reached" and ev.seq >= 0:
                self._queue(self.enc.mission_item_reached_encode(min(ev.seq, C.UINT16_MAX)))
            elif k == "mission_current":
                self._send_stream("MISSION_CURRENT", None)
            elif k in ("mode", "armed", "disarmed"):
                beat = True
                if ev.text:
                    self.statustext(ev.text, max(0, min(7, int(ev.severity))))
        if beat:
            self._send_heartbeats(None)  # confirm mode / arming at once

    def poll(self, wall_time: float, sim_time: float) -> list[tuple[object, bytes]]:
        """Advance timers and return what to send. Never raises."""
        self.wall_time = float(wall_time)
        st = float(sim_time)
        if st + 1.0 < self.sim_time:  # sim clock went backwards (restart): reschedule everything
            self._next_due.clear()
            self._next_hb = self._next_load = self._next_load_nv = None
        self.sim_time = st
        self._tel = None
        try:
            self._poll()
        except Exception as e:
            self.stats["handler_errors"] += 1
            log.warning("poll failed: %s", e, exc_info=True)
        out, self._out = self._out, []
        return out

    def _due(self, attr: str, interval: float) -> bool:
        nxt = getattr(self, attr)
        if nxt is None or self.sim_time >= nxt:
            base = self.sim_time if nxt is None or self.sim_time - nxt > interval else nxt
            setattr(self, attr, base + interval)
            return True
        return False

    def _poll(self) -> None:
        self._events()
        tel = self._telemetry()
        if self._due("_next_hb", 1.0):
            self._send_heartbeats(None)
        if tel is not None:
            for name, iv in self.intervals.items():
                if iv <= 0:
                    continue
                nxt = self._next_due.get(name)
                if nxt is None or self.sim_time >= nxt:
                    min_gap = 0.9 * min(1.0 / self.max_stream_wall_hz, iv)  # never below the asked rate
                    if self.wall_time - self._last_emit_wall.get(name, -1e18) < min_gap:
                        continue
                    base = self.sim_time if nxt is None or self.sim_time - nxt > iv else nxt
                    self._next_due[name] = base + iv
                    self._last_emit_wall[name] = self.wall_time
                    self._send_stream(name, None)
            if self.load_gpi_interval > 0 and self._due("_next_load", self.load_gpi_interval):
                self._queue(T.load_global_position_int(self.load_enc, tel, self.origin), None, self.load_enc)
            if self._due("_next_load_nv", self.load_nv_interval):
                for msg in T.load_named_values(self.enc, tel):
                    self._queue(msg, None, self.enc)
        self.params.poll(self.enc, self.wall_time)
        self.missions.poll(self.enc, self.wall_time)
        self._check_gcs_link()

    def _check_gcs_link(self) -> None:
        if self._gcs_last_wall is None or self._gcs_lost:
            return
        timeout = float(self.vehicle.params.get("FS_GCS_TIMEOUT", 5.0))
        if self.wall_time - self._gcs_last_wall > timeout:
            self._gcs_lost = True
            log.info("GCS heartbeat lost for %.1f s (wall)", self.wall_time - self._gcs_last_wall)
            self.vehicle.gcs_link_lost()

    @property
    def gcs_link_lost(self) -> bool:
        return self._gcs_lost
