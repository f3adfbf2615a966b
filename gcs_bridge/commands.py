"""The command receiver (sans-IO): COMMAND_LONG, COMMAND_INT, SET_MODE and MISSION_SET_CURRENT.

* COMMAND_LONG and COMMAND_INT are normalised into one :class:`Command` and dispatched through a table
  command id -> handler (:meth:`CommandService.register` adds the handlers other services own, e.g.
  the message-interval commands of the telemetry streams). A handler returns a
  :class:`mission.status.Result`; follow-up messages it queues on ``cmd.after`` go out after the ACK.
* Every command addressed to us (target system 0 or ours, component 0 or ours) gets exactly one
  COMMAND_ACK: accepted / in progress, or the refusal's MAV_RESULT with a STATUSTEXT giving the reason;
  an unknown command is UNSUPPORTED; a handler that raises is FAILED. Commands for other systems are
  not answered. Commands addressed to the canister's system go to the ``load_command`` handler and are
  acknowledged by the canister; those addressed to another component of ours (``components``: the
  winch, :mod:`gcs_bridge.winch`) go to its handler and are acknowledged by it (a handler that returns
  None: the component does not exist now, no answer).
* A retry (``confirmation`` > 0) is answered from memory (its ACK repeated: ours was lost), not
  executed again, only when it is the same command with the same parameters (bit for bit, frame
  included) as the last one of that command id from the same peer, GCS system and component, within
  :data:`RETRY_WINDOW_S` wall seconds; anything else (a disarm after an arm, another DO_REPOSITION
  target) is a new command and is executed.
* SET_MODE (the message) is acknowledged as COMMAND_ACK with command = its message id (as ArduPilot).

Units: COMMAND_LONG position params are float32 degrees, COMMAND_INT's x/y degE7; altitudes metres;
converted to ENU metres with :mod:`gcs_bridge.convert` and the geodetic ``origin``.
"""
from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.modes import mode_by_number, mode_name
from gcs_bridge import convert as C
from gcs_bridge.outbox import REPEAT_S
from mission.nav import YawRequest
from mission.status import Result

log = logging.getLogger(__name__)

FORCE_MAGIC = 21196          # COMPONENT_ARM_DISARM param2 that forces arming/disarming (ArduPilot)
RETRY_WINDOW_S = 5.0         # wall seconds a retried command is answered from memory
MAX_REMEMBERED_ACKS = 256

RESULT_CODES = {
    "accepted": mav.MAV_RESULT_ACCEPTED,
    "temporarily_rejected": mav.MAV_RESULT_TEMPORARILY_REJECTED,
    "denied": mav.MAV_RESULT_DENIED,
    "unsupported": mav.MAV_RESULT_UNSUPPORTED,
    "failed": mav.MAV_RESULT_FAILED,
    "in_progress": mav.MAV_RESULT_IN_PROGRESS,
}


def result_code(res: Result) -> int:
    """The MAV_RESULT of a :class:`Result` (an ok result is ACCEPTED or IN_PROGRESS, never a refusal)."""
    code = RESULT_CODES.get(res.code, mav.MAV_RESULT_FAILED)
    if res.ok:
        return mav.MAV_RESULT_ACCEPTED if res.code != "in_progress" else mav.MAV_RESULT_IN_PROGRESS
    if code == mav.MAV_RESULT_ACCEPTED:
        return mav.MAV_RESULT_FAILED
    return code


@dataclass
class Command:
    """COMMAND_LONG or COMMAND_INT in one shape, as it arrived.

    ``p``: params 1..7 as floats (COMMAND_INT: x, y as floats of the ints, z); ``frame`` None for
    COMMAND_LONG (each command says which frame it implies); ``x``/``y`` the degE7 ints of COMMAND_INT;
    ``peer``, ``src_system``, ``src_component``: who sent it; ``wall_time``/``sim_time``: when (s).
    Handlers append callables to ``after`` for messages that must follow the ACK."""

    command: int
    p: list
    is_int: bool
    frame: int | None
    x: int
    y: int
    z: float
    confirmation: int
    src_system: int
    src_component: int
    peer: object
    wall_time: float
    sim_time: float
    after: list = field(default_factory=list)

    @classmethod
    def from_msg(cls, msg, peer, wall_time: float, sim_time: float) -> "Command":
        is_int = msg.get_type() == "COMMAND_INT"
        p = [float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)]
        if is_int:
            x, y, z = int(msg.x), int(msg.y), float(msg.z)
            p += [float(x), float(y), z]
            frame, confirmation = int(msg.frame), 0
        else:
            x = y = 0
            z = float(msg.param7)
            p += [float(msg.param5), float(msg.param6), float(msg.param7)]
            frame, confirmation = None, int(msg.confirmation)
        return cls(int(msg.command), p, is_int, frame, x, y, z, confirmation, msg.get_srcSystem(),
                   msg.get_srcComponent(), peer, float(wall_time), float(sim_time))

    def identity(self) -> tuple:
        """What makes two commands the same command: id, frame and every parameter as the bits they
        travelled as (so NaN equals NaN, and 1.0 never equals 1.0000001)."""
        return (self.command, self.frame, struct.pack("<4f3d" if self.is_int else "<7f", *self.p))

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


Handler = Callable[[Command], Result]


class CommandService:
    def __init__(self, vehicle, outbox, telemetry, origin, sysid: int, compid: int, load_sysid: int,
                 load_compid: int, send_mission_current: Callable | None = None,
                 load_command: Handler | None = None, components: dict | None = None):
        """``telemetry``: the shared :class:`gcs_bridge.snapshot.TelemetrySnapshot`;
        ``send_mission_current(peer)`` reports the mission item in force (after DO_SET_MISSION_CURRENT
        and MISSION_SET_CURRENT); ``load_command(cmd)`` answers commands to the canister's system;
        ``components``: compid -> (handler, its encoder) of our other components."""
        self.vehicle = vehicle
        self.out = outbox
        self.telemetry = telemetry
        self.origin = origin
        self.sysid, self.compid = int(sysid), int(compid)
        self.load_sysid, self.load_compid = int(load_sysid), int(load_compid)
        self._send_mission_current = send_mission_current or (lambda peer: None)
        self._load_command = load_command or (lambda cmd: Result.unsupported(""))
        self.components = dict(components or {})
        # (peer, src sysid, src compid, command id) -> (the command's identity, wall time, MAV_RESULT)
        self._last_ack: dict = {}
        self.handlers: dict[int, Handler] = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mav.MAV_CMD_DO_SET_MODE: lambda cmd: self._set_mode_number(cmd.p[0], cmd.p[1]),
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: lambda cmd: self.vehicle.land(),
            mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda cmd: self.vehicle.rtl(),
            mav.MAV_CMD_MISSION_START: self._mission_start,
            mav.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            mav.MAV_CMD_DO_SET_HOME: self._set_home,
            mav.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            mav.MAV_CMD_DO_REPOSITION: self._reposition,
            mav.MAV_CMD_CONDITION_YAW: self._condition_yaw,
            mav.MAV_CMD_DO_SET_ROI_LOCATION: self._set_roi,
            mav.MAV_CMD_DO_SET_ROI: self._set_roi,
            mav.MAV_CMD_DO_SET_ROI_NONE: lambda cmd: self.vehicle.set_roi(None),
            mav.MAV_CMD_DO_LAND_START: lambda cmd: self.vehicle.land_start(),
            mav.MAV_CMD_RUN_PREARM_CHECKS: lambda cmd: self.vehicle.run_prearm_checks(),
            mav.MAV_CMD_DO_FENCE_ENABLE: lambda cmd: self.vehicle.fence_enable(cmd.p[0], cmd.p[1]),
        }

    def register(self, command: int, handler: Handler) -> None:
        """Route ``command`` (a MAV_CMD id) to ``handler(cmd) -> Result``."""
        self.handlers[int(command)] = handler

    # ------------------------------------------------------------------------------ messages
    def on_command(self, m, peer, wall_time: float, sim_time: float) -> None:
        """COMMAND_LONG or COMMAND_INT."""
        if m.target_system == self.load_sysid and m.target_system != self.sysid:
            if m.target_component in (0, self.load_compid):
                cmd = Command.from_msg(m, peer, wall_time, sim_time)
                self._ack(cmd.command, result_code(self._load_command(cmd)), m, peer)
            return
        comp = self.components.get(m.target_component) if m.target_system == self.sysid else None
        if comp is None and (m.target_system not in (0, self.sysid) or m.target_component not in (0, self.compid)):
            return
        cmd = Command.from_msg(m, peer, wall_time, sim_time)
        key = (peer, cmd.src_system, cmd.src_component, cmd.command, m.target_component if comp else 0)
        ident = cmd.identity()
        if cmd.confirmation > 0:
            prev = self._last_ack.get(key)
            if prev is not None and prev[0] == ident and cmd.wall_time - prev[1] < RETRY_WINDOW_S:
                # a retry of the command we last executed (our ACK was lost): repeat the answer
                self._ack(cmd.command, prev[2], m, peer)
                return
        handler = comp[0] if comp is not None else self.handlers.get(cmd.command)
        try:
            res = handler(cmd) if handler is not None else Result.unsupported("")
            if res is None:          # (a component that is not there now)
                return
        except Exception as e:
            log.warning("command %d failed: %s", cmd.command, e, exc_info=log.isEnabledFor(logging.DEBUG))
            self.out.stats["handler_errors"] += 1
            res = Result.failed(f"command {cmd.command}: internal error")
        code = self._ack_result(cmd.command, res, m, peer)
        self._last_ack.pop(key, None)
        self._last_ack[key] = (ident, cmd.wall_time, code)
        if len(self._last_ack) > MAX_REMEMBERED_ACKS:
            self._last_ack.pop(next(iter(self._last_ack)))
        for fn in cmd.after:
            fn()

    def on_set_mode(self, m, peer, wall_time: float, sim_time: float) -> None:
        """SET_MODE (the message, deprecated but sent by older GCSs): ACKed with its message id."""
        if m.target_system == self.sysid:
            res = self._set_mode_number(m.base_mode, m.custom_mode)
            self._ack_result(mav.MAVLINK_MSG_ID_SET_MODE, res, m, peer)

    def on_mission_set_current(self, m, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_SET_CURRENT (the message): no ACK; MISSION_CURRENT tells the item in force."""
        res = self.vehicle.set_mission_current(int(m.seq))
        if not res.ok and res.reason:
            self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer)
        self._send_mission_current(peer)

    # ------------------------------------------------------------------------------- ACKs
    def _ack(self, command: int, result: int, m, peer, progress: int = 0) -> None:
        enc = self.out.load_enc if getattr(m, "target_system", 0) == self.load_sysid and \
            self.load_sysid != self.sysid else self.out.enc
        comp = self.components.get(getattr(m, "target_component", 0))
        if comp is not None and enc is self.out.enc and m.target_system == self.sysid:
            enc = comp[1]
        self.out.send(enc.command_ack_encode(int(command), int(result), progress, 0,
                                             m.get_srcSystem(), m.get_srcComponent()), peer, enc)

    def _ack_result(self, command: int, res: Result, m, peer) -> int:
        code = result_code(res)
        if not res.ok and res.reason:   # every refusal ACKed; the same reason said once per REPEAT_S
            self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)
        self._ack(command, code, m, peer)
        return code

    # ---------------------------------------------------------------------------- handlers
    def _set_mode_number(self, base_mode, custom_mode) -> Result:
        if not C.finite(base_mode, custom_mode):
            return Result.denied("Invalid mode")
        if not (int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return Result.unsupported("Only custom modes are supported")
        number = int(custom_mode)
        mode = mode_by_number(number)
        if mode is None:
            return Result.denied(f"Mode change to {mode_name(number)} ({number}) failed: not available on "
                                 f"this vehicle")
        return self.vehicle.set_mode(mode)

    def _arm_disarm(self, cmd: Command) -> Result:
        p = cmd.p
        force = C.finite(p[1]) and int(p[1]) == FORCE_MAGIC
        if p[0] == 1.0:
            return self.vehicle.arm(force=force)
        if p[0] == 0.0:
            return self.vehicle.disarm(force=force)
        return Result.unsupported("param1 must be 0 or 1")

    def _takeoff(self, cmd: Command) -> Result:
        """NAV_TAKEOFF: param7 is the altitude above home, as ArduCopter flies it (no default: 0 or less
        is refused by the vehicle, as ArduCopter refuses a take-off "downwards")."""
        return self.vehicle.takeoff(float(cmd.p[6]))

    def _mission_start(self, cmd: Command) -> Result:
        p = cmd.p
        if not C.finite(p[0], p[1]):
            return Result.denied("MISSION_START: param1/param2 (first/last item) is not a number")
        first = int(p[0]) if C.finite(p[0]) and p[0] >= 0 else 0
        last = int(p[1]) if C.finite(p[1]) and p[1] >= 0 else 0
        return self.vehicle.mission_start(first, last)

    def _set_mission_current(self, cmd: Command) -> Result:
        if not C.finite(cmd.p[0]) or cmd.p[0] < 0:
            return Result.denied("Invalid mission item")
        res = self.vehicle.set_mission_current(int(cmd.p[0]))
        cmd.after.append(lambda: self._send_mission_current(None))
        return res

    def _set_home(self, cmd: Command) -> Result:
        zero = (cmd.x, cmd.y) == (0, 0) if cmd.is_int else (cmd.p[4], cmd.p[5]) == (0.0, 0.0)
        if cmd.p[0] == 1.0 or zero:   # ArduPilot (handle_command_do_set_home): param1 1, or lat = lon = 0: here
            return self.vehicle.set_home(None)
        why = C.lat_lon_problem(*cmd.lat_lon_alt()[:2])
        if why:
            return Result.denied(f"DO_SET_HOME: {why}")
        enu = self._position(cmd, long_frame=mav.MAV_FRAME_GLOBAL)  # spec: altitude AMSL
        if enu is None:
            return Result.denied("DO_SET_HOME: position is not a finite latitude/longitude/altitude")
        return self.vehicle.set_home(enu)

    def _change_speed(self, cmd: Command) -> Result:
        speed = cmd.p[1]
        if not C.finite(speed):
            return Result.denied("Invalid speed")
        if speed > 0:
            return self.vehicle.set_speed(float(speed))
        if speed == -2:
            return self.vehicle.set_speed(C.cm_to_m(self.vehicle.params.get("WPNAV_SPEED", 300)))
        if speed == -1:
            return Result.accepted()   # MAVLink: -1 = no change
        return Result.denied(f"DO_CHANGE_SPEED: speed {speed:g} m/s must be > 0, -1 (no change) or -2 (default)")

    def _reposition(self, cmd: Command) -> Result:
        why = C.lat_lon_problem(*cmd.lat_lon_alt()[:2])
        if why:
            return Result.denied(f"DO_REPOSITION: {why}")
        enu = self._position(cmd, long_frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, allow_current=True)
        if enu is None:
            return Result.denied("DO_REPOSITION: target is not a finite latitude/longitude/altitude")
        yaw = None
        if C.finite(cmd.p[3]):
            yaw = C.yaw_ned_to_enu(C.deg_to_rad(cmd.p[3]))
        return self.vehicle.reposition(enu, yaw)

    def _condition_yaw(self, cmd: Command) -> Result:
        """ArduCopter's reading (:meth:`mission.nav.YawRequest.from_condition_yaw`); out of range or NaN:
        FAILED with the reason."""
        req = YawRequest.from_condition_yaw(*cmd.p[:4])
        if isinstance(req, str):
            return Result.failed(req)
        return self.vehicle.set_yaw(*req)

    def _set_roi(self, cmd: Command) -> Result:
        """DO_SET_ROI_LOCATION / DO_SET_ROI: params 5/6 (x/y) the point; 0, 0 clears the ROI (ArduPilot's
        zero location); the altitude does not matter (no gimbal: the nose turns)."""
        if cmd.is_int:
            lat, lon = C.e7_to_deg(cmd.x), C.e7_to_deg(cmd.y)
        else:
            lat, lon = cmd.p[4], cmd.p[5]
        if not C.finite(lat, lon) or not C.valid_lat_lon(lat, lon):
            return Result.denied(f"DO_SET_ROI: {lat!r}, {lon!r} is not a latitude/longitude")
        if lat == 0 and lon == 0:
            return self.vehicle.set_roi(None)
        e, n, _ = self.origin.to_enu(lat, lon, self.origin.alt0)
        return self.vehicle.set_roi((float(e), float(n)))

    def _position(self, cmd: Command, long_frame: int, allow_current: bool = False):
        """ENU position (m) of a global-position command, or None when invalid. COMMAND_LONG's
        param5/6 are float32 degrees (~0.2 m resolution); COMMAND_INT's degE7 are exact.
        ``allow_current``: a missing lat/lon or altitude means the vehicle's current one."""
        lat, lon, alt = cmd.lat_lon_alt()
        tel = self.telemetry.get()
        frame = long_frame if cmd.frame is None else cmd.frame
        frame = C.INT_FRAME_TO_PLAIN.get(frame, frame)
        if frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT):
            return None
        if any(math.isinf(v) for v in (lat, lon, alt)):
            return None   # NaN means "current" (MAVLink); infinity means nothing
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
