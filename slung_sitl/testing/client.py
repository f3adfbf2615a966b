"""A pymavlink ground client for scripts and tests: what a ground station does, with waits that say
what they waited for and what arrived instead.

:class:`GroundClient` wraps one ``pymavlink.mavutil`` connection (``.conn``) to one vehicle. It beats
as a GCS (sysid 255 by default) at 1 Hz of wall time once :meth:`~GroundClient.start_heartbeat` is
called (the vehicle's GCS-loss timeout, FS_GCS_TIMEOUT, counts wall seconds), uploads missions with
the MAVLink mission protocol, changes modes with MAV_CMD_DO_SET_MODE (ArduCopter numbering), arms,
takes off, starts missions and sets parameters.

Time: every wait is counted in **simulation seconds**, read from the vehicle's own clock on the wire
(``time_boot_ms`` of SYSTEM_TIME, ATTITUDE, GLOBAL_POSITION_INT, ...), so a wait of N s means the same
at ``--speedup 1`` and ``--speedup max``. Each wait also has a wall-clock safety limit (``wall_limit``,
default ``30 + 2 * timeout`` s: the vehicle may run as slowly as half real time) so nothing hangs when
the vehicle stops answering. A failed wait raises :class:`SitlError` (an ``AssertionError``, so pytest
reports it as a test failure) naming what was awaited and what arrived.

Units as on the wire, converted to SI here: altitudes in m above home (GLOBAL_POSITION_INT.relative_alt),
times in s.
"""
from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence

from pymavlink import mavutil

from autopilot.modes import Mode, mode_name, number_of

mavlink = mavutil.mavlink

GCS_SYSID = 255
GCS_COMPID = 190
LOAD_SYSID_OFFSET = 100      # the canister is its own MAVLink system: vehicle sysid + 100 (docs/mavlink.md)
LOAD_COMPID = mavlink.MAV_COMP_ID_USER11
STATUSTEXT_CHUNK = 50        # characters per STATUSTEXT; longer texts come in chunks sharing an id

LANDED_STATES = {mavlink.MAV_LANDED_STATE_UNDEFINED: "undefined", mavlink.MAV_LANDED_STATE_ON_GROUND: "on ground",
                 mavlink.MAV_LANDED_STATE_IN_AIR: "in air", mavlink.MAV_LANDED_STATE_TAKEOFF: "taking off",
                 mavlink.MAV_LANDED_STATE_LANDING: "landing"}


class SitlError(AssertionError):
    """Something awaited from the vehicle did not happen (or it refused); the message says what was
    awaited and what arrived."""


GroundClientError = SitlError   # the name slung-sitl's demo and older scripts catch


def result_name(code: int) -> str:
    """``MAV_RESULT_DENIED`` for 2."""
    e = mavlink.enums["MAV_RESULT"].get(int(code))
    return e.name if e is not None else f"MAV_RESULT {code}"


def mission_result_name(code: int) -> str:
    e = mavlink.enums["MAV_MISSION_RESULT"].get(int(code))
    return e.name if e is not None else f"MAV_MISSION_RESULT {code}"


def default_wall_limit(timeout_sim: float) -> float:
    """Wall seconds a wait of ``timeout_sim`` simulated seconds may take at most (vehicle at >= 0.5x)."""
    return 30.0 + 2.0 * float(timeout_sim)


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


def _reasons(texts) -> list[str]:
    """The STATUSTEXTs that can say why a request was refused: WARNING or more severe (the vehicle's
    refusals are WARNING; an INFO text such as the firmware banner on first contact is not a reason)."""
    return [text for _t, severity, text in texts if severity <= mavlink.MAV_SEVERITY_WARNING]


class GroundClient:
    """One pymavlink connection to one vehicle (``url``: any ``mavutil`` connection string, e.g.
    ``udpin:127.0.0.1:14550`` or ``tcp:127.0.0.1:5760``).

    State seen on the wire, updated by every receive: :attr:`sim_time` (s), :attr:`mode` (name),
    :attr:`armed`, :attr:`landed_state`, :attr:`relative_alt` (m above home), :attr:`texts`
    (``(sim s, severity, text)`` of every STATUSTEXT, chunks joined), :attr:`last` (last message of each
    type from the vehicle), :attr:`last_load` (idem from the canister's system). Callbacks:
    :attr:`on_text` ``(severity, text)`` per STATUSTEXT, :attr:`on_message` ``(msg)`` per message."""

    def __init__(self, url: str, source_system: int = GCS_SYSID, heartbeat: bool = True,
                 alive: Callable[[], str | None] | None = None):
        self.url = url
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=GCS_COMPID,
                                               dialect="ardupilotmega", autoreconnect=True)
        self.target_system = 1
        self.target_component = 1
        self.sim_time: float | None = None
        self.mode: str | None = None
        self.armed: bool | None = None
        self.landed_state: int | None = None
        self.relative_alt: float | None = None
        self.texts: list[tuple[float, int, str]] = []
        self.last: dict[str, object] = {}
        self.last_load: dict[str, object] = {}
        self.on_text: Callable[[int, str], None] | None = None      # (severity, text) of each STATUSTEXT
        self.on_message: Callable[[object], None] | None = None     # every message received, any wait
        self._alive = alive                      # () -> None while the vehicle lives, else why not
        self._chunks: dict[int, list] = {}       # STATUSTEXT id -> [severity, parts]
        self._lock = threading.Lock()
        self._beat = heartbeat
        self._stop = threading.Event()
        self._hb_thread: threading.Thread | None = None

    @property
    def load_system(self) -> int:
        """The canister's MAVLink system id (vehicle sysid + 100)."""
        return (self.target_system + LOAD_SYSID_OFFSET - 1) % 255 + 1

    @property
    def mav(self):
        """pymavlink's encoder/sender (``client.mav.param_set_send(...)``)."""
        return self.conn.mav

    # ---- plumbing -----------------------------------------------------------------------------
    def start_heartbeat(self) -> None:
        """Beat as a GCS at 1 Hz (wall clock) from a background thread, the first beat at once (the
        vehicle arms its GCS failsafe only after it has heard a GCS)."""
        if self._hb_thread is None:
            self._hb_thread = threading.Thread(target=self._hb_loop, name="gcs-heartbeat", daemon=True)
            self._hb_thread.start()

    def pause_heartbeat(self, paused: bool) -> None:
        """Stop (``True``) or resume beating: a GCS that goes silent."""
        self._beat = not paused

    def heartbeat(self) -> None:
        with self._lock:
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _hb_loop(self) -> None:
        while True:
            if self._beat:
                try:
                    self.heartbeat()
                except (OSError, ValueError):
                    pass
            if self._stop.wait(1.0):
                return

    def close(self) -> None:
        self._stop.set()
        if self._hb_thread is not None:
            self._hb_thread.join(2.0)
        try:
            self.conn.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def send(self, fn: str, *args) -> None:
        """``conn.mav.<fn>(*args)`` under the sending lock (the heartbeat thread sends too)."""
        with self._lock:
            getattr(self.conn.mav, fn)(*args)

    def _record(self, m) -> None:
        if self.on_message is not None:
            self.on_message(m)
        t = m.get_type()
        src = m.get_srcSystem()
        if src == self.load_system:
            self.last_load[t] = m
            return
        if src != self.target_system:
            return
        tb = getattr(m, "time_boot_ms", None)
        if tb is not None:  # the vehicle's simulated clock (ms since boot)
            s = float(tb) / 1000.0
            if self.sim_time is None or s > self.sim_time:
                self.sim_time = s
        if t == "STATUSTEXT":
            self._statustext(m)
            return
        if m.get_srcComponent() != self.target_component:
            return
        self.last[t] = m
        if t == "HEARTBEAT":
            if m.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
                self.mode = mode_name(m.custom_mode)
                self.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        elif t == "EXTENDED_SYS_STATE":
            self.landed_state = int(m.landed_state)
        elif t == "GLOBAL_POSITION_INT":
            self.relative_alt = m.relative_alt / 1000.0

    def _statustext(self, m) -> None:
        sid = int(getattr(m, "id", 0) or 0)
        text = m.text if isinstance(m.text, str) else m.text.decode("ascii", "replace")
        text = text.rstrip("\x00")
        if sid == 0:
            for other in list(self._chunks):
                self._text_done(other)
            self._add_text(int(m.severity), text)
            return
        for other in [k for k in self._chunks if k != sid]:
            self._text_done(other)
        entry = self._chunks.setdefault(sid, [int(m.severity), []])
        entry[1].append(text)
        if len(text) < STATUSTEXT_CHUNK:
            self._text_done(sid)

    def _text_done(self, sid: int) -> None:
        sev, parts = self._chunks.pop(sid)
        self._add_text(sev, "".join(parts))

    def _add_text(self, severity: int, text: str) -> None:
        self.texts.append((self.sim_time if self.sim_time is not None else 0.0, severity, text))
        if self.on_text:
            self.on_text(severity, text)

    def _check_alive(self) -> None:
        why = self._alive() if self._alive is not None else None
        if why:
            raise SitlError(why)

    def recv(self, types=None, timeout: float = 1.0, cond=None, system: int | None = None):
        """The next message from the vehicle (or from ``system``) whose type is in ``types`` and for
        which ``cond(msg)`` holds, within ``timeout`` wall seconds; else None."""
        deadline = time.monotonic() + timeout
        sysid = self.target_system if system is None else system
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if m is None:
                self._check_alive()
                continue
            if m.get_type() == "BAD_DATA":
                continue
            self._record(m)
            if m.get_srcSystem() != sysid:
                continue
            if (types is None or m.get_type() in types) and (cond is None or cond(m)):
                return m

    def drain(self) -> int:
        """Read (and record) whatever is waiting in the socket, without blocking; returns how many."""
        n = 0
        while True:
            m = self.conn.recv_match(blocking=False)
            if m is None:
                return n
            if m.get_type() != "BAD_DATA":
                self._record(m)
                n += 1

    def wait_heartbeat(self, timeout: float = 10.0):
        """The vehicle's first HEARTBEAT (component 1), within ``timeout`` wall s; adopts its sysid."""
        m = self.recv({"HEARTBEAT"}, timeout, system=None,
                      cond=lambda m: m.get_srcComponent() == 1 and m.autopilot != mavlink.MAV_AUTOPILOT_INVALID)
        if m is None:
            # the vehicle may have another sysid (--instance N): take any autopilot's heartbeat
            t0 = time.monotonic()
            while m is None and time.monotonic() - t0 < 1.0:
                m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                if m is not None and (m.get_srcComponent() != 1 or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID):
                    m = None
            if m is None:
                raise SitlError(f"no HEARTBEAT from a vehicle on {self.url} within {timeout:g} s (wall)")
        self.target_system = m.get_srcSystem()
        self.conn.target_system = self.target_system
        self.conn.target_component = 1
        self._record(m)
        return m

    # ---- waiting in simulation time -------------------------------------------------------------
    def wait_for(self, what: str, types, cond=None, timeout: float = 30.0, wall_limit: float | None = None,
                 arrived: Callable[[], str] | None = None, system: int | None = None):
        """The first message of ``types`` (from the vehicle, or ``system``) with ``cond(msg)`` true within
        ``timeout`` simulated seconds. Else :class:`SitlError`: "waited <timeout> sim s for <what>;
        <arrived()>" (``arrived`` describes what came instead; default: the last message of each type)."""
        wall_limit = default_wall_limit(timeout) if wall_limit is None else wall_limit
        t_wall = time.monotonic()
        # the wait's clock starts at the first vehicle time that arrives during it: the last one known
        # may be stale (the caller read the connection itself for a while), and counting from it would
        # end the wait before the vehicle had a chance to answer
        called_at, start = self.sim_time, None
        sysid = self.target_system if system is None else system
        while True:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                self._check_alive()
            elif m.get_type() != "BAD_DATA":
                self._record(m)
                if m.get_srcSystem() == sysid and (types is None or m.get_type() in types) and \
                        (cond is None or cond(m)):
                    return m
            if start is None and self.sim_time is not None and self.sim_time != called_at:
                start = self.sim_time
            sim_waited = (self.sim_time - start) if start is not None else 0.0
            wall_waited = time.monotonic() - t_wall
            if sim_waited > timeout or wall_waited > wall_limit:
                if sim_waited > timeout:
                    head = f"waited {timeout:g} s of simulated time for {what}"
                else:
                    head = (f"waited {wall_waited:.0f} s of wall time (safety limit; {sim_waited:.1f} s simulated"
                            f"{', the vehicle clock did not advance' if sim_waited == 0 else ''}) for {what}")
                got = arrived() if arrived is not None else self._describe_last(types)
                raise SitlError(f"{head}; {got}")

    def _describe_last(self, types) -> str:
        names = sorted(types) if types else []
        seen = [f"last {n}: {_fields(self.last.get(n))}" for n in names if n in self.last]
        return "; ".join(seen) if seen else "none of " + ", ".join(names) + " arrived"

    def _state(self) -> str:
        alt = f"{self.relative_alt:.2f} m" if self.relative_alt is not None else "?"
        t = f"{self.sim_time:.1f} s" if self.sim_time is not None else "?"
        landed = LANDED_STATES.get(self.landed_state, "?") if self.landed_state is not None else "?"
        return f"vehicle at t={t}: mode {self.mode}, {'armed' if self.armed else 'disarmed'}, {landed}, alt {alt}"

    def _recent_texts(self, since: float | None, n: int = 6) -> str:
        txt = [x[2] for x in self.texts if since is None or x[0] >= since][-n:]
        return "STATUSTEXT: " + (" | ".join(repr(t) for t in txt) if txt else "none")

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass (receiving and recording all the while)."""
        if self.sim_time is None:
            self.wait_for("the vehicle's clock", None, lambda m: self.sim_time is not None, timeout=1.0)
        end = self.sim_time + float(seconds)
        try:
            self.wait_for(f"t={end:.1f} s", None, lambda m: self.sim_time >= end, timeout=seconds + 1.0)
        except SitlError:
            if self.sim_time is None or self.sim_time < end:
                raise

    def watch(self, types: Iterable[str], seconds: float, system: int | None = None) -> Iterator:
        """Yield every message of ``types`` from the vehicle (or ``system``, e.g. :attr:`load_system`) for
        ``seconds`` of simulated time."""
        types = set(types)
        if self.sim_time is None:
            self.wait_for("the vehicle's clock", None, lambda m: self.sim_time is not None, timeout=1.0)
        end = self.sim_time + float(seconds)
        sysid = self.target_system if system is None else system
        t_wall = time.monotonic()
        limit = default_wall_limit(seconds)
        while self.sim_time < end:
            if time.monotonic() - t_wall > limit:
                raise SitlError(f"watched {types} for {limit:.0f} s of wall time but only "
                                f"{self.sim_time - (end - seconds):.1f} of {seconds:g} s were simulated")
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                self._check_alive()
                continue
            if m.get_type() == "BAD_DATA":
                continue
            self._record(m)
            if m.get_srcSystem() == sysid and m.get_type() in types:
                yield m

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
    def upload_mission(self, mission, timeout: float = 5.0, check: bool = True) -> int:
        """Upload ``mission`` (``MissionItem``s with seq 0 = home, or the path of a plan YAML, .waypoints
        or .plan file) with MISSION_COUNT / MISSION_ITEM_INT; returns the MISSION_ACK type. With
        ``check``, a refusal raises :class:`SitlError` with the vehicle's reason. ``timeout``: wall s
        without an answer."""
        items: Sequence = read_mission(mission) if isinstance(mission, (str, bytes)) or hasattr(mission, "__fspath__") \
            else mission
        n = len(items)
        first_text = len(self.texts)
        self.send("mission_count_send", self.target_system, self.target_component, n, mavlink.MAV_MISSION_TYPE_MISSION)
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
                    raise SitlError(f"mission upload ({n} items incl. home) refused: {mission_result_name(res)}"
                                    + (f" ({' | '.join(why)})" if why else ""))
                return res
            asked.append(m.seq)
            if not 0 <= m.seq < n:
                continue
            it = items[m.seq]
            self.send("mission_item_int_send", self.target_system, self.target_component, it.seq, int(it.frame),
                      int(it.command), 1 if it.seq == 0 else 0, int(it.autocontinue), it.param1, it.param2,
                      it.param3, it.param4, round(it.x * 1e7), round(it.y * 1e7), float(it.z),
                      mavlink.MAV_MISSION_TYPE_MISSION)
        raise SitlError(f"mission upload of {n} items timed out: the vehicle asked for items {asked[-10:]} "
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


def _fields(m) -> str:
    if m is None:
        return "none"
    d = m.to_dict()
    d.pop("mavpackettype", None)
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items())


def _cmd_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(int(cmd))
    return e.name if e is not None else str(cmd)
