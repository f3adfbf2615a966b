"""The sans-IO MAVLink protocol core: bytes and clocks in, bytes out. No sockets, no wall clock.

``MavlinkCore.receive(data, peer, wall_time, sim_time)`` feeds raw bytes from one peer (any hashable
id the adapter chooses); ``MavlinkCore.poll(wall_time, sim_time)`` returns ``[(peer | None, frame)]``
to send (None = every known peer / output). One MAVLink frame per entry.

``MavlinkCore`` is the **router**: it parses each peer's bytes (robust parsing, signature checks),
drops our own frames echoed back, and hands every message to the microservice that owns its type
(:data:`MavlinkCore.routes`, a table), each a class of its own with time passed in:

* :mod:`gcs_bridge.commands`: COMMAND_LONG / COMMAND_INT / SET_MODE / MISSION_SET_CURRENT, the ACKs;
* :mod:`gcs_bridge.position_targets`: SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT, and the guided "go to"
  (MISSION_ITEM with current = 2, ArduPilot's convention: dronekit's simple_goto);
* :mod:`gcs_bridge.streams`: HEARTBEAT, telemetry streams and their rates, AUTOPILOT_VERSION, the
  canister, the vehicle's events, TIMESYNC;
* :mod:`gcs_bridge.gcs_link`: GCS heartbeats, FS_GCS_TIMEOUT in wall time;
* :mod:`gcs_bridge.rc_input`: RC_CHANNELS_OVERRIDE / MANUAL_CONTROL, RC_OVERRIDE_TIME in wall time;
* :mod:`gcs_bridge.params_server`: PARAM_REQUEST_LIST / _READ / PARAM_SET;
* :mod:`gcs_bridge.mission_server`: the mission transfer protocol (mission, fence, rally: one store
  each, :mod:`gcs_bridge.mission_store`);
* :mod:`gcs_bridge.ftp`: MAVLink FTP (what it serves: :mod:`gcs_bridge.ftp_files`);
* :mod:`gcs_bridge.log_server`: the log download (LOG_REQUEST_LIST / _DATA / _END, LOG_ERASE).

They share the outgoing side (:class:`gcs_bridge.outbox.Outbox`: encoders, signing clock, queue) and
one telemetry snapshot per poll (:class:`gcs_bridge.snapshot.TelemetrySnapshot`); no service calls
another except through a callable the router hands it.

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

from gcs_bridge.admission import BULK, CLASS_BY_ID, PEER_RATE_HZ, PeerBudget, split_frames
from gcs_bridge.commands import CommandService
from gcs_bridge.failure_injection import FailureInjection
from gcs_bridge.ftp import FtpServer
from gcs_bridge.ftp_files import vehicle_files
from gcs_bridge.gcs_link import GcsLinkWatchdog
from gcs_bridge.identity import LOAD_COMPID, load_sysid_for
from gcs_bridge.log_server import LogServer
from gcs_bridge.mission_server import MissionServer
from gcs_bridge.mission_store import FenceStore, MissionStore, RallyStore
from gcs_bridge.outbox import Outbox
from gcs_bridge.params_server import ParamServer
from gcs_bridge.position_targets import PositionTargetService
from gcs_bridge.rc_input import RcInputService
from gcs_bridge.setup_commands import SetupCommands
from gcs_bridge.signing import SigningState
from gcs_bridge.snapshot import TelemetrySnapshot
from gcs_bridge.storage import StorageHealth
from gcs_bridge.streams import TelemetryStreams
from gcs_bridge.winch import COMPID as WINCH_COMPID, WinchCommands

log = logging.getLogger(__name__)

MAX_PEERS = 64
BEATING_S = 5.0      # wall s a peer's last HEARTBEAT protects it from eviction by newcomers


class _Peer:
    """One link partner: its own parser (a frame may span TCP reads) and its budget
    (:class:`gcs_bridge.admission.PeerBudget`). Signature checks go to the vehicle's one
    :class:`gcs_bridge.signing.SigningState`: replay protection is per signing stream (link id,
    system, component), whatever socket or source port a frame comes from."""

    def __init__(self, key, signing: SigningState | None):
        self.key = key
        self.parser = mav.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        if signing is not None:
            signing.install(self.parser)
        self.last_wall = 0.0
        self.last_beat = -math.inf    # wall time of its last HEARTBEAT
        self.budget = PeerBudget()
        self.limited = 0              # frames dropped by the budget


class MavlinkCore:
    """The router of one vehicle (``sysid``/``compid``) and its canister (``load_sysid``, default
    sysid + 100; ``load_compid``). ``vehicle``: an :class:`autopilot.interface.VehicleAPI` (plus
    ``params`` and ``origin``, the geodetic frame of ENU); ``signing_key``: 32 bytes or None;
    ``frame_sink(wall_time, frame)``: sees every frame sent and received (the .tlog writer);
    ``signing_path``: where the signing timestamp persists (the restart rule of
    :mod:`gcs_bridge.signing`; None = not persisted); ``param_rate_hz``: PARAM_VALUEs per wall second of a list download; ``default_rates_hz``: stream
    name -> Hz when nobody asked; ``load_position_hz``: the canister's GLOBAL_POSITION_INT rate;
    ``logs``: the onboard logs' :class:`gcs_bridge.dataflash.store.LogStore` (the log download and FTP
    ``/APM/LOGS``; None: no logs)."""

    def __init__(self, vehicle, sysid: int, compid: int = 1, origin=None, signing_key: bytes | None = None,
                 load_compid: int = LOAD_COMPID, frame_sink=None, param_rate_hz: float = 1000.0,
                 default_rates_hz: dict | None = None, load_position_hz: float = 5.0,
                 load_sysid: int | None = None, signing_path=None, wall_time: float | None = None,
                 logs=None):
        if origin is None:
            origin = vehicle.origin
        self.vehicle = vehicle
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.load_compid = int(load_compid)
        self.load_sysid = int(load_sysid) if load_sysid is not None else load_sysid_for(self.sysid)
        self.origin = origin
        self.stats = {"rx_frames": 0, "rx_bad": 0, "rx_unknown": 0, "rx_rejected_signature": 0,
                      "handler_errors": 0, "tx_frames": 0, "parse_errors": 0, "rx_rate_limited": 0}
        # the signing state starts from the wall clock the adapter passes (restart rule); 0 = unknown
        self.signing = SigningState(signing_key, signing_path, wall_time or 0.0) if signing_key is not None else None
        self.outbox = Outbox(self.sysid, self.compid, self.load_sysid, self.load_compid,
                             frame_sink=frame_sink, stats=self.stats, signing=self.signing)
        self.signing_key = self.outbox.signing_key
        self.frame_sink = frame_sink
        self.peers: OrderedDict = OrderedDict()
        self.wall_time = 0.0
        self.sim_time = 0.0
        self.telemetry = TelemetrySnapshot(vehicle, self.stats)
        # the vehicle's storage faults (what -> reason): a failed save, reported in SYS_STATUS
        self.health = getattr(vehicle, "storage_faults", None)
        if not isinstance(self.health, dict):
            self.health = {}
        #: every store that fails says so (SYS_STATUS's LOGGING bit, a STATUSTEXT): the telemetry log's
        #: and the flight reports' writers report to it (``storage.report``, from any thread)
        self.storage = StorageHealth(self.health, self.outbox)
        # the microservices
        out = self.outbox
        self.streams = TelemetryStreams(vehicle, out, self.telemetry, origin, self.sysid,
                                        default_rates_hz=default_rates_hz, load_position_hz=load_position_hz,
                                        health=self.health)
        self.winch = WinchCommands(vehicle, self.telemetry)
        self.commands = CommandService(vehicle, out, self.telemetry, origin, self.sysid, self.compid,
                                       self.load_sysid, self.load_compid,
                                       send_mission_current=self.streams.send_mission_current,
                                       load_command=self.streams.load_command,
                                       components={WINCH_COMPID: (self.winch.component, out.winch_enc)})
        self.commands.register(mav.MAV_CMD_DO_WINCH, self.winch.autopilot)
        for command, handler in (self.streams.command_handlers() | SetupCommands(vehicle).handlers()
                                 | FailureInjection(vehicle).handlers()).items():
            self.commands.register(command, handler)
        self.targets = PositionTargetService(vehicle, out, self.telemetry, origin)
        self.gcs_link = GcsLinkWatchdog(vehicle, out)
        self.params = ParamServer(vehicle.params, out, rate_hz=param_rate_hz, health=self.health)
        self.missions = MissionServer(vehicle, out, self.telemetry, origin,
                                      stores=[MissionStore(vehicle, self.telemetry, origin), FenceStore(vehicle),
                                              RallyStore(vehicle)])
        self.ftp = FtpServer(vehicle_files(vehicle.params, logs), out)
        self.logs = LogServer(logs, out, self.telemetry)
        self.rc = RcInputService(vehicle, out, self.sysid)
        ours, ftp = self._for_us, self._for_us_ftp
        # message type -> (addressing check or None, handler(msg, peer, wall_time, sim_time));
        # everything else (GCS telemetry, RADIO_STATUS, SYSTEM_TIME, ...) is ignored
        self.routes = {
            "HEARTBEAT": (None, self.gcs_link.on_heartbeat),
            "COMMAND_LONG": (None, self.commands.on_command),        # addressing: the command receiver's
            "COMMAND_INT": (None, self.commands.on_command),
            "SET_MODE": (None, self.commands.on_set_mode),
            "MISSION_SET_CURRENT": (ours, self.commands.on_mission_set_current),
            "SET_POSITION_TARGET_LOCAL_NED": (ours, self.targets.on_local_ned),
            "SET_POSITION_TARGET_GLOBAL_INT": (ours, self.targets.on_global_int),
            "SET_ATTITUDE_TARGET": (ours, self.targets.on_attitude_target),
            "REQUEST_DATA_STREAM": (ours, self.streams.on_request_data_stream),
            "TIMESYNC": (None, self.streams.on_timesync),
            "PARAM_REQUEST_LIST": (ours, self.params.on_request_list),
            "PARAM_REQUEST_READ": (ours, self.params.on_request_read),
            "PARAM_SET": (ours, self.params.on_set),
            "MISSION_COUNT": (ours, self.missions.on_count),
            "MISSION_ITEM_INT": (ours, self._on_mission_item),
            "MISSION_ITEM": (ours, self._on_mission_item),
            "MISSION_REQUEST_LIST": (ours, self.missions.on_request_list),
            "MISSION_REQUEST_INT": (ours, self.missions.on_request),
            "MISSION_REQUEST": (ours, self.missions.on_request),
            "MISSION_ACK": (ours, self.missions.on_ack),
            "MISSION_CLEAR_ALL": (ours, self.missions.on_clear_all),
            "FILE_TRANSFER_PROTOCOL": (ftp, self.ftp.on_message),
            "LOG_REQUEST_LIST": (ours, self.logs.on_request_list),
            "LOG_REQUEST_DATA": (ours, self.logs.on_request_data),
            "LOG_REQUEST_END": (ours, self.logs.on_request_end),
            "LOG_ERASE": (ours, self.logs.on_erase),
            "RC_CHANNELS_OVERRIDE": (ours, self.rc.on_override),
            "MANUAL_CONTROL": (None, self.rc.on_manual_control),     # addressing: its target field
        }
        # services with timers, polled in this order
        self.pollers = (self.storage, self.streams, self.params, self.ftp, self.logs, self.missions,
                        self.gcs_link, self.rc)

    # ==================================================================== input
    def _peer(self, key) -> _Peer:
        p = self.peers.get(key)
        if p is None:
            if len(self.peers) >= MAX_PEERS:
                self._evict()
            p = _Peer(key, self.signing)
            self.peers[key] = p
        else:
            self.peers.move_to_end(key)
        return p

    def _evict(self) -> None:
        """Make room for a newcomer: the least recently heard peer that has not beaten for
        BEATING_S (a GCS that keeps beating is never evicted by newcomers), else the least recently heard."""
        victim = next(iter(self.peers))
        for key, q in self.peers.items():
            if self.wall_time - q.last_beat > BEATING_S:
                victim = key
                break
        self._forget(victim)

    def _forget(self, key) -> None:
        self.peers.pop(key, None)
        self.gcs_link.forget(key)

    def _admitted(self, p: _Peer, data: bytes) -> bytes:
        """The part of a UDP datagram the peer's budget takes (:mod:`gcs_bridge.admission`): all of it,
        the frames of the classes it takes, or nothing. The rest is counted in ``rx_rate_limited``."""
        spans = split_frames(data)
        budget, wall = p.budget, self.wall_time
        if spans is None:    # not whole frames: bulk, as one
            if budget.admit(BULK, wall):
                return data
            kept, dropped = (), 1
        else:
            kept = [s for s in spans if budget.admit(CLASS_BY_ID.get(s[2], BULK), wall)]
            if len(kept) == len(spans):
                return data
            dropped = len(spans) - len(kept)
        self.stats["rx_rate_limited"] += dropped
        p.limited += dropped
        if p.limited == dropped:
            log.warning("peer %r exceeds its budget of %g frames/s: shedding bulk frames first, never "
                        "its heartbeats", p.key, PEER_RATE_HZ)
        return b"".join(data[a:b] for a, b, _ in kept)

    def receive(self, data: bytes, peer, wall_time: float, sim_time: float, stream: bool = False) -> None:
        """Feed bytes received from ``peer``. Never raises. A UDP peer beyond its budget
        (:mod:`gcs_bridge.admission`) has its bulk frames, then its control frames, dropped unparsed
        (``stats["rx_rate_limited"]``), never its heartbeats.

        ``stream=False`` (UDP): ``data`` is one datagram, which holds whole frames only, so an
        incomplete frame left from an earlier datagram is discarded first (garbage cannot swallow
        the next good frame). ``stream=True`` (TCP): bytes continue the previous ones."""
        self.wall_time = float(wall_time)
        self.sim_time = float(sim_time)
        self.outbox.wall_time = self.wall_time
        try:
            p = self._peer(peer)
            p.last_wall = self.wall_time
            if not stream:
                data = self._admitted(p, data)
                if not data:
                    return
                if p.parser.buf_len() > 0:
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
                self._forget(peer)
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
                if t == "HEARTBEAT":
                    p.last_beat = self.wall_time
                route = self.routes.get(t)
                if route is None:
                    continue
                addressed, handler = route
                if addressed is None or addressed(m):
                    handler(m, p.key, self.wall_time, self.sim_time)
            except Exception as e:
                self.stats["handler_errors"] += 1
                log.warning("error handling %s from %r: %s", getattr(m, "get_type", lambda: "?")(), peer, e,
                            exc_info=log.isEnabledFor(logging.DEBUG))

    def _on_mission_item(self, m, peer, wall_time: float, sim_time: float) -> None:
        """An item of an upload, or (``current`` 2 or 3, ArduPilot's convention) a guided "go to"."""
        if int(m.current) in (2, 3) and int(getattr(m, "mission_type", 0)) == mav.MAV_MISSION_TYPE_MISSION:
            self.targets.on_guided_item(m, peer, wall_time, sim_time)
        else:
            self.missions.on_item(m, peer, wall_time, sim_time)

    def _for_us(self, msg) -> bool:
        """Addressed to our system and component (0 = broadcast)."""
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, self.compid)

    def _for_us_ftp(self, msg) -> bool:
        return self._for_us(msg) and getattr(msg, "target_network", 0) == 0

    # ==================================================================== output
    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO, peer=None) -> None:
        """Queue a STATUSTEXT from the vehicle (e.g. the runner's "cannot keep pace")."""
        self.outbox.statustext(text, severity, peer)

    def poll(self, wall_time: float, sim_time: float) -> list[tuple[object, bytes]]:
        """Advance every service's timers and return what to send. Never raises."""
        self.wall_time = float(wall_time)
        self.outbox.wall_time = self.wall_time
        st = float(sim_time)
        if st + 1.0 < self.sim_time:  # sim clock went backwards (restart): reschedule everything
            self.streams.reschedule()
        self.sim_time = st
        self.telemetry.invalidate()
        for service in self.pollers:
            try:
                service.poll(self.wall_time, self.sim_time)
            except Exception as e:
                self.stats["handler_errors"] += 1
                log.warning("poll of %s failed: %s", type(service).__name__, e, exc_info=True)
        if self.signing is not None:
            self.signing.poll(self.wall_time)
            if self.signing.save_error:
                self.storage.fault("signing", f"Signing timestamp not saved: {self.signing.save_error}")
            elif "signing" in self.health:
                self.storage.cleared("signing", "Signing timestamp saved")
        return self.outbox.drain()

    def close(self) -> None:
        """Flush what persists (the signing timestamp, debounced parameter saves). Never raises."""
        for flush in ([self.signing.flush] if self.signing is not None else []) + [self.params.flush]:
            try:
                flush()
            except Exception as e:
                log.error("flush at exit failed: %s", e)

    def next_due(self) -> tuple[float, float]:
        """(sim s, wall s): before both, :meth:`poll` has nothing to send (no stream, heartbeat,
        retry, parameter or link timer is due), so the caller may sleep until then (or until input).
        A service without ``next_due`` constrains neither."""
        sim = wall = math.inf
        for service in self.pollers:
            nd = getattr(service, "next_due", None)
            if nd is not None:
                s, w = nd()
                sim, wall = min(sim, s), min(wall, w)
        return sim, wall

    def use_tx_space(self, space_of) -> None:
        """The adapter's ``peer -> bytes the link can take now``, which bulk answers respect."""
        self.outbox.space_of = space_of

    @property
    def gcs_link_lost(self) -> bool:
        return self.gcs_link.lost
