"""A pymavlink ground client for scripts and tests: what a ground station does, with waits that say
what they waited for and what arrived instead.

:class:`GroundClient` is a :class:`~slung_sitl.testing.link.VehicleLink` (one pymavlink connection to one
vehicle, whose whole API it offers, and the waits counted in the vehicle's simulated time) that does
what QGC and MAVProxy do with ArduCopter: it beats as a GCS (sysid 255 by default) at 1 Hz of wall time
once :meth:`~VehicleLink.start_heartbeat` is called (the vehicle's GCS-loss timeout, FS_GCS_TIMEOUT,
counts wall seconds), uploads missions with the MAVLink mission protocol, changes modes with
MAV_CMD_DO_SET_MODE (ArduCopter numbering), arms, takes off, starts missions and sets parameters.
"""
from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Sequence

from autopilot.modes import Mode, mode_name, number_of
from slung_sitl.testing.link import (GCS_COMPID, GCS_SYSID, LANDED_STATES, GroundClientError, SitlError,  # noqa: F401
                                     VehicleLink, _cmd_name, _reasons, default_wall_limit, mavlink,
                                     mission_result_name, result_name)


def read_mission(path) -> list:
    """The mission items (``mission.items.MissionItem``, seq 0 = home) of a mission file: a sampling
    plan YAML (docs/missions.md; its problems raise ``physics.schema.ConfigError`` naming each field),
    a QGC WPL 110 ``.waypoints`` or a QGC ``.plan``."""
    # imported here: the mission modules pull in the physics package (numba), which a client that
    # only flies items it was given does not need
    from mission.formats import read_mission_file, sniff
    from mission.plan import parse_plan
    from physics.schema import ConfigError, parse_yaml

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror if isinstance(e, OSError) else e})") from None
    if sniff(text) != "yaml":
        return list(read_mission_file(path).items)
    plan = parse_plan(parse_yaml(text, str(path)))
    if plan.errors:
        raise ConfigError(f"{path}: " + "; ".join(plan.errors))
    return list(plan.items)



REASON_WAIT_S = 2.0     # wall s a refusal waits for the vehicle's reason (its STATUSTEXT follows the ACK)

class GroundClient(VehicleLink):
    """A ground station on one vehicle (``url``: any ``mavutil`` connection string): modes, arming,
    take-off, GUIDED targets, missions, parameters, and waits on the vehicle's state (docs/testing.md).
    Everything pymavlink's connection has is there too (:class:`~slung_sitl.testing.link.VehicleLink`)."""

    def wait_mode(self, name: str, timeout: float = 30.0) -> None:
        """Until the vehicle's HEARTBEAT shows mode ``name``."""
        want = number_of(Mode(name))
        seen: list[str] = []
        t0 = self.sim_time

        def cond(m):
            if m.get_srcComponent() != self.target_component or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                return False
            got = mode_name(m.custom_mode)
            if not seen or seen[-1] != got:
                seen.append(got)
            return m.custom_mode == want
        if self.mode == name:
            return
        self.wait_for(f"mode {name}", {"HEARTBEAT"}, cond, timeout,
                      arrived=lambda: f"modes seen: {', '.join(seen) or 'no HEARTBEAT'}; {self._state()}; "
                                      + self._recent_texts(t0))

    def wait_armed(self, armed: bool = True, timeout: float = 30.0) -> None:
        """Until the HEARTBEAT shows the vehicle armed (``armed=False``: disarmed)."""
        t0 = self.sim_time
        if self.armed is armed:
            return

        def cond(m):
            return m.get_srcComponent() == self.target_component and m.autopilot != mavlink.MAV_AUTOPILOT_INVALID \
                and bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == armed
        self.wait_for("the vehicle " + ("armed" if armed else "disarmed"), {"HEARTBEAT"}, cond, timeout,
                      arrived=lambda: f"{self._state()}; {self._recent_texts(t0)}")

    def wait_disarmed(self, timeout: float = 30.0) -> None:
        self.wait_armed(False, timeout)

    def wait_armable(self, timeout: float = 10.0) -> None:
        """Until SYS_STATUS reports the pre-arm checks healthy (what QGC shows as "Ready to fly")."""
        bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
        t0 = self.sim_time
        ss = self.last.get("SYS_STATUS")
        if ss is not None and ss.onboard_control_sensors_health & bit:
            return
        self.wait_for("SYS_STATUS with the pre-arm checks healthy", {"SYS_STATUS"},
                      lambda m: m.onboard_control_sensors_health & bit, timeout,
                      arrived=lambda: f"{self._state()}; {self._recent_texts(t0)}")

    def wait_landed(self, timeout: float = 120.0, disarmed: bool = True) -> None:
        """Until EXTENDED_SYS_STATE says on the ground (and, with ``disarmed``, the vehicle has disarmed:
        the end of a flight, when the vehicle writes its flight report)."""
        t0 = self.sim_time
        on_ground = mavlink.MAV_LANDED_STATE_ON_GROUND

        def done():
            return self.landed_state == on_ground and (not disarmed or self.armed is False)
        if done():
            return
        self.wait_for("the vehicle landed" + (" and disarmed" if disarmed else ""),
                      {"EXTENDED_SYS_STATE", "HEARTBEAT"}, lambda m: done(), timeout,
                      arrived=lambda: f"{self._state()}; {self._recent_texts(t0)}")

    def wait_altitude(self, min_m: float, max_m: float = math.inf, timeout: float = 30.0) -> float:
        """Until GLOBAL_POSITION_INT.relative_alt (m above home) is within [min_m, max_m]; returns it."""
        m = self.wait_for(f"altitude within [{min_m:g}, {max_m:g}] m above home", {"GLOBAL_POSITION_INT"},
                          lambda m: min_m <= m.relative_alt / 1000.0 <= max_m, timeout,
                          arrived=lambda: self._state())
        return m.relative_alt / 1000.0

    def wait_statustext(self, pattern: str, timeout: float = 30.0, since: float | None = None) -> str:
        """The first STATUSTEXT (chunks joined) matching the regular expression ``pattern`` that arrives
        from now on (``since``: also those received since that sim time, e.g. ``since=0`` for all)."""
        rx = re.compile(pattern)
        if since is None:
            first = len(self.texts)
        else:
            first = next((i for i, x in enumerate(self.texts) if x[0] >= since), len(self.texts))
        found: list[str] = []

        def match(_m=None) -> bool:
            for _t, _sev, text in self.texts[first:]:
                if rx.search(text):
                    found.append(text)
                    return True
            return False
        if not match():
            self.wait_for(f"a STATUSTEXT matching {pattern!r}", {"STATUSTEXT"}, match, timeout,
                          arrived=lambda: "arrived instead: " + (" | ".join(repr(x[2]) for x in self.texts[first:][-8:])
                                                                 or "no STATUSTEXT") + f"; {self._state()}")
        return found[0]

    # ---- commands ---------------------------------------------------------------------------------
    def command(self, cmd: int, *params: float, timeout: float = 3.0, retries: int = 3) -> int:
        """COMMAND_LONG ``cmd`` (params 1..7), retried with an incremented confirmation; the
        COMMAND_ACK result (MAV_RESULT). ``timeout``: wall s per try."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        for attempt in range(retries):
            self.send("command_long_send", self.target_system, self.target_component, cmd, attempt, *p)
            ack = self.recv({"COMMAND_ACK"}, timeout, cond=lambda m: m.command == cmd)
            if ack is not None:
                return int(ack.result)
        raise SitlError(f"no COMMAND_ACK for command {_cmd_name(cmd)} after {retries} tries of {timeout:g} s; "
                        f"{self._state()}")

    def command_ok(self, cmd: int, *params: float, what: str | None = None) -> None:
        """:meth:`command`, raising :class:`SitlError` unless it is ACCEPTED (with the vehicle's reason)."""
        n = len(self.texts)
        self._check_result(self.command(cmd, *params), what or _cmd_name(cmd), n)

    def _check_result(self, res: int, what: str, first_text: int) -> None:
        """Raise :class:`SitlError` unless ``res`` is ACCEPTED, with the vehicle's reasons (its texts
        from index ``first_text`` on)."""
        if res != mavlink.MAV_RESULT_ACCEPTED:
            self.drain()
            why = _reasons(self.texts[first_text:])
            if not why:       # (the vehicle's reason goes out at its next poll, after the ACK: wait for it)
                self.recv({"STATUSTEXT"}, REASON_WAIT_S, cond=lambda m: m.severity <= mavlink.MAV_SEVERITY_WARNING)
                why = _reasons(self.texts[first_text:])
            raise SitlError(f"{what} refused: {result_name(res)}"
                            + (f" ({' | '.join(why)})" if why else "") + f"; {self._state()}")

    def set_mode(self, name: str, timeout: float = 5.0) -> None:
        """DO_SET_MODE ``name`` and wait until the HEARTBEAT shows it (``timeout`` sim s)."""
        num = number_of(Mode(name))
        self.command_ok(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, num,
                        what=f"mode {name}")
        self.wait_mode(name, timeout)

    def arm(self, timeout: float = 5.0) -> None:
        """Arm and wait for the armed HEARTBEAT."""
        self.command_ok(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, what="arming")
        self.wait_armed(True, timeout)

    def disarm(self, force: bool = False, timeout: float = 5.0) -> None:
        self.command_ok(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0, what="disarming")
        self.wait_armed(False, timeout)

    def takeoff(self, alt_m: float, timeout: float = 60.0, tolerance_m: float = 0.5) -> float:
        """As QGC does for ArduCopter: GUIDED, arm, NAV_TAKEOFF to ``alt_m`` above home; waits until the
        vehicle is within ``tolerance_m`` of it and returns the altitude reached."""
        if self.mode != "GUIDED":
            self.set_mode("GUIDED")
        if not self.armed:
            self.arm()
        self.command_ok(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, float(alt_m), what=f"take-off to {alt_m:g} m")
        return self.wait_altitude(alt_m - tolerance_m, alt_m + tolerance_m, timeout)

    def position(self) -> tuple[float, float, float] | None:
        """(north m, east m, up m) from the EKF origin, from the last LOCAL_POSITION_NED (None before one)."""
        m = self.last.get("LOCAL_POSITION_NED")
        return None if m is None else (float(m.x), float(m.y), -float(m.z))

    def fly_to(self, north_m: float, east_m: float, alt_m: float, timeout: float = 60.0,
               radius_m: float = 1.0) -> tuple[float, float, float]:
        """In GUIDED: SET_POSITION_TARGET_LOCAL_NED to (north, east) m from the EKF origin at ``alt_m`` above
        it; waits until LOCAL_POSITION_NED is within ``radius_m`` of it and returns that position."""
        mask = (mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
                | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
        self.send("set_position_target_local_ned_send", 0, self.target_system, self.target_component,
                  mavlink.MAV_FRAME_LOCAL_NED, mask, float(north_m), float(east_m), -float(alt_m),
                  0, 0, 0, 0, 0, 0, 0, 0)

        def near(m):
            return math.dist((m.x, m.y, -m.z), (north_m, east_m, alt_m)) <= radius_m
        m = self.wait_for(f"the vehicle within {radius_m:g} m of north {north_m:g}, east {east_m:g}, "
                          f"up {alt_m:g} m", {"LOCAL_POSITION_NED"}, near, timeout,
                          arrived=lambda: f"{self._state()}, at (north, east, up) "
                                          f"{tuple(round(x, 2) for x in self.position() or ())}")
        return float(m.x), float(m.y), -float(m.z)

    def start_mission(self) -> None:
        """Start the uploaded mission as QGC and MAVProxy do with ArduCopter on the ground: GUIDED, arm,
        MAV_CMD_MISSION_START. The arm and the start go out together (then both acknowledgements are
        read): flat out the vehicle's clock runs on between two round trips, seconds of sim time on
        the ground, against DISARM_DELAY's 10 s."""
        if self.mode != "GUIDED":
            self.set_mode("GUIDED")
        if self.armed:
            self.command_ok(mavlink.MAV_CMD_MISSION_START, 0, 0, what="mission start")
            return
        arm, start = mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_MISSION_START
        n = len(self.texts)
        self.send("command_long_send", self.target_system, self.target_component, arm, 0, 1, *[0.0] * 6)
        self.send("command_long_send", self.target_system, self.target_component, start, 0, *[0.0] * 7)
        results: dict[int, int] = {}
        deadline = time.monotonic() + 3.0
        while len(results) < 2 and time.monotonic() < deadline:
            ack = self.recv({"COMMAND_ACK"}, max(0.0, deadline - time.monotonic()),
                            cond=lambda m: m.command in (arm, start) and m.command not in results)
            if ack is not None:
                results[int(ack.command)] = int(ack.result)
        for cmd, what in ((arm, "arming"), (start, "mission start")):
            res = results[cmd] if cmd in results else self.command(cmd, *((1,) if cmd == arm else (0, 0)))
            self._check_result(res, what, n)
        self.wait_armed(True)

    # ---- missions ---------------------------------------------------------------------------------
    def upload_mission(self, mission, timeout: float = 5.0, check: bool = True,
                       mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> int:
        """Upload ``mission`` (``MissionItem``s with seq 0 = home, or the path of a plan YAML, .waypoints
        or .plan file) with MISSION_COUNT / MISSION_ITEM_INT; returns the MISSION_ACK type. With
        ``check``, a refusal raises :class:`SitlError` with the vehicle's reason. ``timeout``: wall s
        without an answer. ``mission_type``: MAV_MISSION_TYPE_FENCE or _RALLY uploads a fence or rally
        points instead (items from seq 0, e.g. :meth:`mission.geofence.GeoFence.items`)."""
        items: Sequence = read_mission(mission) if isinstance(mission, (str, bytes)) or hasattr(mission, "__fspath__") \
            else mission
        n = len(items)
        first_text = len(self.texts)
        what = {mavlink.MAV_MISSION_TYPE_FENCE: "fence", mavlink.MAV_MISSION_TYPE_RALLY: "rally"}.get(mission_type, "mission")
        self.send("mission_count_send", self.target_system, self.target_component, n, mission_type)
        deadline = time.monotonic() + timeout + 0.5 * n
        asked: list[int] = []
        while time.monotonic() < deadline:
            m = self.recv({"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"}, 2.0)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                res = int(m.type)
                if check and res != mavlink.MAV_MISSION_ACCEPTED:
                    self.drain()
                    why = _reasons(self.texts[first_text:])
                    raise SitlError(f"{what} upload ({n} items{' incl. home' if what == 'mission' else ''}) refused: "
                                    f"{mission_result_name(res)}" + (f" ({' | '.join(why)})" if why else ""))
                return res
            asked.append(m.seq)
            if not 0 <= m.seq < n:
                continue
            it = items[m.seq]
            self.send("mission_item_int_send", self.target_system, self.target_component, it.seq, int(it.frame),
                      int(it.command), 1 if it.seq == 0 else 0, int(it.autocontinue), it.param1, it.param2,
                      it.param3, it.param4, round(it.x * 1e7), round(it.y * 1e7), float(it.z), mission_type)
        raise SitlError(f"{what} upload of {n} items timed out: the vehicle asked for items {asked[-10:]} "
                        f"and sent no MISSION_ACK")

    # ---- parameters ---------------------------------------------------------------------------------
    def get_param(self, name: str, timeout: float = 3.0, retries: int = 3) -> float:
        """PARAM_REQUEST_READ ``name``: its value."""
        for _ in range(retries):
            self.send("param_request_read_send", self.target_system, self.target_component, name.encode(), -1)
            m = self.recv({"PARAM_VALUE"}, timeout, cond=lambda m: m.param_id == name)
            if m is not None:
                return float(m.param_value)
        raise SitlError(f"no PARAM_VALUE for {name} (is it a parameter of this vehicle? `slung-sitl params`)")

    def set_param(self, name: str, value: float, timeout: float = 3.0, retries: int = 3) -> float:
        """PARAM_SET ``name`` = ``value`` and wait for the PARAM_VALUE echo; returns the value in force.
        An unknown name or a refused value raises :class:`SitlError` with the vehicle's STATUSTEXT."""
        n = len(self.texts)
        for _ in range(retries):
            self.send("param_set_send", self.target_system, self.target_component, name.encode(), float(value),
                      mavlink.MAV_PARAM_TYPE_REAL32)

            def answered(m):
                if m.get_type() == "PARAM_VALUE":
                    return m.param_id == name
                return any(f"parameter {name}" in t for _, _, t in self.texts[n:])
            m = self.recv({"PARAM_VALUE", "STATUSTEXT"}, timeout, cond=answered)
            if m is None:
                continue
            why = [t for _, _, t in self.texts[n:] if name in t or "Param" in t]
            if m.get_type() == "STATUSTEXT":
                raise SitlError(f"PARAM_SET {name}={value:g}: {why[-1] if why else 'refused'}")
            got = float(m.param_value)
            if not math.isclose(got, float(value), rel_tol=1e-6, abs_tol=1e-6):
                self.drain()
                why = [t for _, _, t in self.texts[n:] if "Param" in t or name in t]
                raise SitlError(f"PARAM_SET {name}={value:g} refused, {name} stays {got:g}"
                                + (f": {why[-1]}" if why else ""))
            return got
        raise SitlError(f"no PARAM_VALUE for {name} after {retries} PARAM_SETs of {timeout:g} s")

    # ---------------------------------------------------------------------------- the pilot's sticks
    def rc_override(self, **channels: int) -> None:
        """One RC_CHANNELS_OVERRIDE, as MAVProxy's ``rc``: ``ch3=1700`` (µs), 0 releases a channel; the
        channels not named are left as they are (UINT16_MAX for 1-8, 0 for 9-18). The vehicle drops the
        override after RC_OVERRIDE_TIME (3 s) without a new one: send again (or use :meth:`joystick`)."""
        ch = [65535] * 8 + [0] * 10
        for k, v in channels.items():
            ch[int(k.removeprefix("ch")) - 1] = int(v)
        self.send("rc_channels_override_send", self.target_system, self.target_component, *ch)

    def joystick(self, rate_hz: float = 25.0) -> "Joystick":
        """A joystick sending MANUAL_CONTROL at ``rate_hz`` of wall time from a thread, as QGroundControl's
        (25 Hz): x (pitch, forward +), y (roll, right +), r (yaw) -1000..1000, z (throttle) 0..1000,
        centred with the throttle at mid until :meth:`Joystick.set`; :meth:`Joystick.stop` stops it."""
        return Joystick(self, rate_hz)


class Joystick:
    """MANUAL_CONTROL at a fixed wall-clock rate (:meth:`GroundClient.joystick`)."""

    def __init__(self, client: GroundClient, rate_hz: float):
        self.client, self.period = client, 1.0 / rate_hz
        self.axes = {"x": 0, "y": 0, "z": 500, "r": 0}
        self.sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="joystick", daemon=True)
        self._thread.start()

    def set(self, **axes: int) -> None:
        self.axes.update({k: int(v) for k, v in axes.items()})

    def _run(self) -> None:
        c = self.client
        while not self._stop.wait(self.period):
            a = self.axes
            try:
                c.send("manual_control_send", c.target_system, a["x"], a["y"], a["z"], a["r"], 0)
                self.sent += 1
            except (OSError, ValueError):
                pass

    def stop(self) -> None:
        """Stop sending (a joystick unplugged): RC_OVERRIDE_TIME later the vehicle has lost its pilot."""
        self._stop.set()
        self._thread.join(timeout=2.0)
