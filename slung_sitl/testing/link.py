"""The link to one vehicle on the wire, counted in the vehicle's own time: the pymavlink connection
(whose whole API a :class:`VehicleLink` offers: ``link.mav.command_long_send(...)``, ``link.recv_match(...)``,
``link.messages``), the state it shows (mode, armed, landed state, altitude, STATUSTEXTs chunks joined),
a GCS heartbeat thread, and the waits every ground-station action is built on.

Time: every wait is counted in **simulation seconds**, read from the vehicle's own clock on the wire
(``time_boot_ms`` of SYSTEM_TIME, ATTITUDE, GLOBAL_POSITION_INT, ...), so a wait of N s means the same
at ``--speedup 1`` and ``--speedup max``. Each wait also has a wall-clock safety limit (``wall_limit``,
default ``30 + 2 * timeout`` s: the vehicle may run as slowly as half real time) so nothing hangs when
the vehicle stops answering. A failed wait raises :class:`SitlError` (an ``AssertionError``, so pytest
reports it as a test failure) naming what was awaited and what arrived.

Every message the connection parses, whoever reads it (this class's waits or the pymavlink API called
directly), updates the state (a pymavlink message hook). Units as on the wire, converted to SI here:
altitudes in m above home (GLOBAL_POSITION_INT.relative_alt), times in s.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Iterator

from pymavlink import mavutil

from autopilot.modes import mode_name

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


def _reasons(texts) -> list[str]:
    """The STATUSTEXTs that can say why a request was refused: WARNING or more severe (the vehicle's
    refusals are WARNING; an INFO text such as the firmware banner on first contact is not a reason)."""
    return [text for _t, severity, text in texts if severity <= mavlink.MAV_SEVERITY_WARNING]


class VehicleLink:
    """One pymavlink connection to one vehicle (``url``: any ``mavutil`` connection string, e.g.
    ``udpin:127.0.0.1:14550`` or ``tcp:127.0.0.1:5760``).

    It *is* that connection for anything it does not define itself: every attribute of pymavlink's
    ``mavfile`` (``recv_match``, ``recv_msg``, ``messages``, ``param_fetch_all``, ``arducopter_arm``,
    ``motors_armed_wait``, ``location`` ...) is the connection's (``.conn``); ``.mav`` is its
    MAVLink object, whose ``*_send`` methods take the link's sending lock (the heartbeat thread sends
    too). Defined here instead, with the same names: :meth:`wait_heartbeat` (also adopts the vehicle's
    system id; raises :class:`SitlError` after ``timeout`` instead of blocking for ever) and, in
    :class:`~slung_sitl.testing.client.GroundClient`, ``set_mode(name)`` (a mode name, confirmed by the
    HEARTBEAT).

    State seen on the wire, updated by every message received: :attr:`sim_time` (s), :attr:`mode`
    (name), :attr:`armed`, :attr:`landed_state`, :attr:`relative_alt` (m above home), :attr:`texts`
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
        self._lock = threading.RLock()
        # one sender at a time, whoever sends (the heartbeat thread, this class, pymavlink's API called
        # directly: ``link.mav.command_long_send``, ``link.param_set_send`` ...): every sender ends in
        # the MAVLink object's send
        raw_send = self.conn.mav.send

        def send(*args, **kwargs):
            with self._lock:
                return raw_send(*args, **kwargs)
        self.conn.mav.send = send
        self._beat = heartbeat
        self._stop = threading.Event()
        self._hb_thread: threading.Thread | None = None
        self.conn.message_hooks.append(self._hook)   # every message parsed, whoever reads the connection

    @property
    def load_system(self) -> int:
        """The canister's MAVLink system id (vehicle sysid + 100)."""
        return (self.target_system + LOAD_SYSID_OFFSET - 1) % 255 + 1

    def __getattr__(self, name: str):
        """Anything not defined here is the pymavlink connection's (``recv_match``, ``messages`` ...)."""
        conn = self.__dict__.get("conn")
        if conn is None or name.startswith("__"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        try:
            return getattr(conn, name)
        except AttributeError:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r} (nor has its "
                                 f"pymavlink connection, {type(conn).__name__})") from None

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
        """``conn.mav.<fn>(*args)`` (``link.mav.<fn>(*args)`` says the same)."""
        getattr(self.conn.mav, fn)(*args)

    def _hook(self, conn, m) -> None:
        if m.get_type() != "BAD_DATA":
            self._record(m)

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
            if m.get_type() == "BAD_DATA" or m.get_srcSystem() != sysid:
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
                n += 1

    def wait_heartbeat(self, blocking: bool = True, timeout: float | None = None):
        """The vehicle's first HEARTBEAT (component 1), within ``timeout`` wall s (default 10; pymavlink's
        signature, a number first is the timeout); adopts its sysid. :class:`SitlError` if none came
        (``blocking=False``: None when none is waiting)."""
        if not isinstance(blocking, bool):            # wait_heartbeat(20): this kit's older signature
            blocking, timeout = True, float(blocking)
        timeout = 10.0 if timeout is None else float(timeout)
        if not blocking:
            m = self.conn.recv_match(type="HEARTBEAT", blocking=False)
            if m is None or m.get_srcComponent() != 1 or m.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                return None
            self._adopt(m)
            return m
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
        self._adopt(m)
        return m

    def _adopt(self, m) -> None:
        """Talk to the system whose HEARTBEAT ``m`` is (pymavlink's target too)."""
        self.target_system = m.get_srcSystem()
        self.conn.target_system = self.target_system
        self.conn.target_component = 1
        self._record(m)      # (recorded by the hook before the system was known)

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
            if m.get_type() != "BAD_DATA" and m.get_srcSystem() == sysid and m.get_type() in types:
                yield m


def _fields(m) -> str:
    if m is None:
        return "none"
    d = m.to_dict()
    d.pop("mavpackettype", None)
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items())


def _cmd_name(cmd: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(int(cmd))
    return e.name if e is not None else str(cmd)
