"""GUIDED position targets (sans-IO): SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT
-> ``vehicle.set_position_target(PositionTarget)`` in ENU metres, yaw from East (ERRATA §1).

* ``type_mask``: position, velocity, yaw and yaw rate each used or ignored as a whole; a partial
  position or velocity mask is dropped (ArduPilot ignores those too); acceleration is not used.
* LOCAL_NED frames: LOCAL_NED (from the origin), LOCAL_OFFSET_NED (from the vehicle), BODY_NED,
  BODY_OFFSET_NED and BODY_FRD (x forward / y right rotated by the current heading, from the
  vehicle). GLOBAL_INT frames: GLOBAL (AMSL) and GLOBAL_RELATIVE_ALT (above home), and their *_INT.
* MISSION_ITEM(_INT) with ``current`` 2 / 3 outside an upload: ArduPilot's guided "go to" / change of
  altitude (dronekit's ``simple_goto``), answered by MISSION_ACK.
* SET_ATTITUDE_TARGET (GUIDED's angle control, MAVSDK's offboard attitude): the attitude quaternion
  (NED <- FRD) as roll, pitch and yaw, the thrust as ArduCopter reads it (a climb rate:
  :func:`autopilot.modes.guided.climb_rate`); body rates given with the attitude are ArduCopter's
  feed-forward and not used. As ArduCopter, a target whose thrust is ignored, whose quaternion is not of
  unit length or whose body rates are given in part makes the vehicle hold where it is (ArduCopter
  re-initialises GUIDED), with the reason said; body rates alone (the attitude ignored) are refused so.
* NaN or out-of-range values, unknown frames and targets with nothing to fly are dropped silently
  (a stream of targets needs no ACK); a target the vehicle refuses gets a STATUSTEXT with its reason,
  at most once per :data:`gcs_bridge.outbox.REPEAT_S` wall seconds for the same reason.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.interface import AttitudeTarget, PositionTarget
from gcs_bridge import convert as C
from gcs_bridge.outbox import REPEAT_S

POS_IGNORE = mav.POSITION_TARGET_TYPEMASK_X_IGNORE | mav.POSITION_TARGET_TYPEMASK_Y_IGNORE \
    | mav.POSITION_TARGET_TYPEMASK_Z_IGNORE
VEL_IGNORE = mav.POSITION_TARGET_TYPEMASK_VX_IGNORE | mav.POSITION_TARGET_TYPEMASK_VY_IGNORE \
    | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE
BODY_FRAMES = frozenset({mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED, mav.MAV_FRAME_BODY_FRD})
LOCAL_FRAMES = frozenset({mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED}) | BODY_FRAMES


class PositionTargetService:
    def __init__(self, vehicle, outbox, telemetry, origin):
        """``telemetry``: the shared :class:`gcs_bridge.snapshot.TelemetrySnapshot` (offsets are taken
        from the position and heading it reports); ``origin``: the geodetic frame of ENU."""
        self.vehicle = vehicle
        self.out = outbox
        self.telemetry = telemetry
        self.origin = origin

    def on_local_ned(self, m, peer, wall_time: float, sim_time: float) -> None:
        mask = int(m.type_mask)
        frame = int(m.coordinate_frame)
        tel = self.telemetry.get()
        if tel is None:
            return
        pos = vel = None
        yaw_ned_now = C.yaw_enu_to_ned(tel.euler[2])
        body = frame in BODY_FRAMES
        if frame not in LOCAL_FRAMES:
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
        self._apply(pos, vel, mask, m.yaw, m.yaw_rate, peer)

    def on_global_int(self, m, peer, wall_time: float, sim_time: float) -> None:
        mask = int(m.type_mask)
        frame = C.INT_FRAME_TO_PLAIN.get(int(m.coordinate_frame), int(m.coordinate_frame))
        tel = self.telemetry.get()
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
        self._apply(pos, vel, mask, m.yaw, m.yaw_rate, peer)

    def on_guided_item(self, m, peer, wall_time: float, sim_time: float) -> None:
        """MISSION_ITEM / MISSION_ITEM_INT sent outside an upload with ``current`` = 2 (fly there) or 3
        (change altitude): ArduPilot's guided "go to" (dronekit's ``simple_goto``, QGC's "Go to location"
        for ArduPilot). Flown as a GUIDED position target and answered by MISSION_ACK: ACCEPTED, or
        MAV_MISSION_ERROR with the vehicle's reason as STATUSTEXT (as ArduPilot: GUIDED mode needed)."""
        tel = self.telemetry.get()
        frame = C.INT_FRAME_TO_PLAIN.get(int(m.frame), int(m.frame))
        if m.get_type() == "MISSION_ITEM_INT":
            lat, lon = C.e7_to_deg(m.x), C.e7_to_deg(m.y)
        else:
            lat, lon = float(m.x), float(m.y)
        alt = float(m.z)
        if tel is None:
            result = mav.MAV_MISSION_ERROR
        elif frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT):
            result = mav.MAV_MISSION_UNSUPPORTED_FRAME
        elif not C.finite(alt):
            result = mav.MAV_MISSION_INVALID_PARAM7
        elif int(m.current) == 2 and not C.valid_lat_lon(lat, lon):
            result = mav.MAV_MISSION_INVALID_PARAM5_X
        else:
            if int(m.current) == 2:
                e, n, _ = self.origin.to_enu(lat, lon, self.origin.alt0)
            else:
                e, n = tel.pos_enu[0], tel.pos_enu[1]
            u = alt - self.origin.alt0 if frame == mav.MAV_FRAME_GLOBAL else tel.home_enu[2] + alt
            res = self.vehicle.set_position_target(PositionTarget(pos_enu=(float(e), float(n), float(u))))
            result = mav.MAV_MISSION_ACCEPTED if res.ok else mav.MAV_MISSION_ERROR
            if not res.ok and res.reason:
                self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)
        self.out.send(self.out.enc.mission_ack_encode(m.get_srcSystem(), m.get_srcComponent(), result,
                                                      int(getattr(m, "mission_type", 0))), peer)

    def _apply(self, pos, vel, mask, yaw, yaw_rate, peer) -> None:
        psi = None
        rate = None
        if not mask & mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE and C.finite(yaw):
            psi = C.yaw_ned_to_enu(float(yaw))
        if not mask & mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE and C.finite(yaw_rate):
            rate = C.yaw_rate_ned_to_enu(float(yaw_rate))
        if pos is None and vel is None and psi is None and rate is None:
            return
        res = self.vehicle.set_position_target(PositionTarget(pos_enu=pos, vel_enu=vel, yaw=psi, yaw_rate=rate))
        if not res.ok and res.reason:   # a GCS streams targets: the reason once per REPEAT_S, not per target
            self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)

    def on_attitude_target(self, m, peer, wall_time: float, sim_time: float) -> None:
        """SET_ATTITUDE_TARGET, as ArduCopter's ``handle_message_set_attitude_target``."""
        mask = int(m.type_mask)
        rates_ignored = [bool(mask & b) for b in (mav.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE,
                                                  mav.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
                                                  mav.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)]
        why = ""
        if mask & mav.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE:
            why = "Attitude target: thrust ignored in type_mask"
        elif any(rates_ignored) and not all(rates_ignored):
            why = "Attitude target: body rates given in part"
        elif mask & mav.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            why = "Attitude target: only body rates: roll and pitch rates are not flown here (send an attitude)"
        elif not C.finite(*m.q, m.thrust) or abs(sum(float(a) * float(a) for a in m.q) - 1.0) >= 1e-3:
            why = "Attitude target: the quaternion is not of unit length (or NaN)"
        tel = self.telemetry.get()
        if tel is None:
            return
        if why:
            # ArduCopter re-initialises GUIDED (the vehicle holds where it is); in another mode it is ignored
            res = self.vehicle.set_position_target(PositionTarget(pos_enu=C.as_tuple3(tel.pos_enu)))
            self.out.statustext(why if res.ok else res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)
            return
        phi, theta, psi = C.euler_ned_to_enu(C.euler_from_quat(m.q))
        res = self.vehicle.set_attitude_target(AttitudeTarget(phi, theta, psi, float(m.thrust)))
        if not res.ok and res.reason:
            self.out.statustext(res.reason, mav.MAV_SEVERITY_WARNING, peer, repeat_s=REPEAT_S)
