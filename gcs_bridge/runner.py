"""The pacing loop: a vehicle behind the MAVLink protocol core and its socket adapter.

The simulation advances in whole navigation periods (``vehicle.advance``: the control ticks of one
period in one call of the control loop's kernel) paced to the wall clock times ``speedup``. The
loop **sleeps** in the adapter's ``select`` until the protocol core has something due
(:meth:`MavlinkCore.next_due`: a telemetry stream or heartbeat in sim time, a retry, parameter or
link timer in wall time; at most ``MAX_SLEEP_S``) or a frame arrives; it never polls. On waking it
advances the vehicle by the whole periods due (the sim never runs ahead of the wall clock, and
trails it by less than a wake; the periods of a wake in one ``advance``), then polls the core once;
input is handled at the present sim time
and answered at once. The vehicle flies the same whatever the wakes: only the sim times of inputs
matter. With ``--speedup max`` it advances as
fast as it can, servicing the sockets every ``SERVICE_PERIOD_S`` of wall time. When it cannot keep
pace it says so (log and STATUSTEXT, at most every 10 s) and re-bases its schedule instead of trying
to catch up with a burst.

Given a ``restart`` (the composition root's: old vehicle -> new vehicle built from its state dir), a
vehicle that asks for a restart (PREFLIGHT_REBOOT_SHUTDOWN: ``vehicle.reboot_requested``) is restarted
as a board restarts: its ACK out, the deferred parameter saves and the signing timestamp flushed, the
link silent for :data:`REBOOT_GAP_S` wall seconds (input dropped, TCP clients disconnected), then the new
vehicle behind a new protocol core (its system id SYSID_THISMAV as stored) on the same sockets.

**Input before judgement**: when the sockets have not been read for :data:`STALL_S` of wall time (the
process was stopped, or starved of CPU), every wake reads what waited in them before the core judges
a wall-clock timeout (the GCS's heartbeats of those seconds are in the socket buffers, not lost), and
the stall is reported as such ("Sim cannot keep pace ... the process did not run for N s"), not as a
GCS link loss.
"""
from __future__ import annotations

import logging
import math
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs_bridge.adapter import DEFAULT_OUTS, MAX_TCP_CLIENTS, Adapter
from gcs_bridge.core import MavlinkCore

log = logging.getLogger(__name__)

SERVICE_PERIOD_S = 0.02    # wall time between socket services (and polls) when running flat out:
                           # every stream still goes out at its wall-rate cap (50 Hz), 4x fewer snapshots
INPUT_CHECK_S = 0.002      # flat out: wall time between non-blocking looks for input, so that a client's
                           # command acts within ~2 ms of wall time (a few tenths of a sim second), not
                           # a SERVICE_PERIOD_S later (seconds of sim time: an arm followed by MISSION_START
                           # raced DISARM_DELAY); each look is one epoll_wait with no timeout
MAX_HOLD_S = 0.05          # never hold the sockets longer than this while catching up
FLAT_OUT_PERIODS = 25      # flat out: navigation periods per vehicle.advance between the looks for input
                           # (0.5 s of sim time, 1-5 ms of wall time here): a hover's quiet periods run in
                           # one watched kernel call of up to that length (x 1.36 in sim s per CPU s
                           # against 5 periods, in-process A/B of the stack bench)
CATCH_UP_PERIODS = 10      # navigation periods per vehicle.advance while catching up: a wake's periods in
                           # one call, which runs the quiet ones in one kernel call (autopilot.vehicle);
                           # MAX_HOLD_S is checked between calls
MAX_SLEEP_S = 0.1          # the longest sleep (a stop request is seen within it)
MIN_SLEEP_S = 0.001        # the shortest: at most ~1000 wakes per wall second at a high speed-up
LAG_WARN_S = 0.25          # sim seconds behind schedule before we call it "cannot keep pace"
REBOOT_GAP_S = 4.0         # wall seconds a restarting vehicle is silent (a board's bootloader and start;
                           # longer than QGroundControl's 3.5 s link timeout: the GCS sees the link drop)
STALL_S = 0.5              # wall seconds without reading the sockets that count as a stall of the process
DRAIN_ROUNDS = 32          # reads of every ready socket after a stall (each at most 256 datagrams a socket)


def parse_speedup(s) -> float:
    """'max' -> math.inf; else a positive float."""
    if isinstance(s, (int, float)):
        v = float(s)
    elif str(s).strip().lower() in ("max", "inf", "0"):
        return math.inf
    else:
        v = float(s)
    if not (v > 0):
        raise ValueError("speedup must be > 0 or 'max'")
    return v


def control_dt(vehicle) -> float:
    """The vehicle's control period (s): its ``control_dt`` (or ``dt_s``/``tick_s``), else 10 ms."""
    for name in ("control_dt", "dt_s", "tick_s"):
        v = getattr(vehicle, name, None)
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    return 0.01


class _PacedLoop:
    """What both pacing loops share: :meth:`step` (the subclass's one wake) run until a predicate, a
    timeout or :meth:`stop`, in the calling thread or a background one; ``close`` on leaving a ``with``."""

    THREAD_NAME = "slung-sitl-loop"

    def _init_loop(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def step(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def run_until(self, predicate=None, timeout_wall: float | None = None) -> bool:
        """Run in this thread until ``predicate()`` is true (-> True), the timeout passes or
        :meth:`stop` is called (-> False)."""
        t0 = time.monotonic()
        while not self._stop.is_set():
            if predicate is not None and predicate():
                return True
            if timeout_wall is not None and time.monotonic() - t0 > timeout_wall:
                return False
            self.step()
        return False

    def start(self):
        """Run the loop in a background (daemon) thread; an error that stops it is kept in ``error``."""
        self._stop.clear()

        def _main():
            try:
                self.run_until()
            except BaseException as e:  # surfaced to the caller (tests) through .error
                self.error = e
                log.exception("%s stopped by an error", self.THREAD_NAME)

        self._thread = threading.Thread(target=_main, name=self.THREAD_NAME, daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Runner(_PacedLoop):
    """The pacing loop: vehicle + MavlinkCore + Adapter. Use :meth:`run_until` in the calling thread,
    or :meth:`start` / :meth:`stop` for a background thread (tests)."""

    THREAD_NAME = "slung-sitl-runner"

    def __init__(self, vehicle, core=None, adapter=None, speedup=1.0, outs=None, tcp_port=None,
                 sysid: int = 1, tlog=None, signing_key=None, signing_path=None, allow=(), restart=None,
                 tcp_clients: int = MAX_TCP_CLIENTS, logs=None):
        """``restart(old_vehicle) -> new_vehicle``: how the vehicle is rebuilt when it asks for a
        restart (None: it cannot be restarted, and says so); ``logs``: the onboard logs' store
        (:class:`gcs_bridge.dataflash.store.LogStore`), served to the GCSs across restarts."""
        self.vehicle = vehicle
        self.tlog = tlog
        self._core_kwargs = dict(signing_key=signing_key, frame_sink=tlog, signing_path=signing_path, logs=logs)
        if core is None:
            core = MavlinkCore(vehicle, sysid=sysid, origin=vehicle.origin, wall_time=time.time(),
                               **self._core_kwargs)
        self.core = core
        if tlog is not None and hasattr(tlog, "on_fault") and hasattr(core, "storage"):
            tlog.on_fault = lambda why: core.storage.report("tlog", f"Telemetry log stopped: {why}")
        if adapter is None:
            adapter = Adapter(core, outs=DEFAULT_OUTS if outs is None else outs, tcp_port=tcp_port, allow=allow,
                              tcp_clients=tcp_clients)
        self.adapter = adapter
        self.speedup = parse_speedup(speedup)
        self.restart = restart
        self.restarts = 0
        self._attach(vehicle)
        # advance in navigation periods where possible: the vehicle runs all control ticks of a period
        # in one call of the control loop's kernel (autopilot.loop)
        nav = getattr(vehicle, "nav_dt", None)
        self.chunk_ticks = max(1, int(round(nav / self.dt))) if isinstance(nav, (int, float)) and nav > 0 else 1
        self._init_loop()
        self._base_wall = None
        self._base_sim = None
        self._want_rebase = False
        self._wake_at = -math.inf     # monotonic time of the next wake (step)
        self._last_lag_warn = -math.inf
        self.lag_warnings = 0
        self._read_at = time.monotonic()   # when the sockets were last read
        self._stall = 0.0             # wall s of a stall of the process not yet reported

    def _attach(self, vehicle) -> None:
        """Pace ``vehicle``: SIM_SPEEDUP mirrors the pace and a PARAM_SET of it changes it live (0 = max);
        the vehicle may restart when there is a ``restart``."""
        params = getattr(vehicle, "params", None)
        if params is not None and hasattr(params, "on_change") and "SIM_SPEEDUP" in params:
            params.set("SIM_SPEEDUP", 0.0 if math.isinf(self.speedup) else min(self.speedup, 1000.0), persist=False)
            params.on_change(self._param_changed)
        if hasattr(vehicle, "can_reboot"):
            vehicle.can_reboot = self.restart is not None
        self.dt = control_dt(vehicle)

    def _reboot(self) -> None:
        """The vehicle's restart (see the module doc)."""
        old = self.vehicle
        self.adapter.send(self.core.poll(time.time(), old.time_s))    # the ACK (and what else is due)
        self.core.close()
        self.adapter.core = _Silent()
        self.adapter.drop_tcp_clients()
        end = time.monotonic() + REBOOT_GAP_S
        while not self._stop.is_set() and time.monotonic() < end:
            self.adapter.service(min(MAX_SLEEP_S, max(0.0, end - time.monotonic())), 0.0)
        new = self.restart(old)
        sysid = int(new.params["SYSID_THISMAV"]) if "SYSID_THISMAV" in getattr(new, "params", {}) else self.core.sysid
        self.vehicle = new
        self.core = MavlinkCore(new, sysid=sysid, origin=new.origin, wall_time=time.time(), **self._core_kwargs)
        self.adapter.core = self.core
        self._attach(new)
        self._base_wall = None
        self._wake_at = -math.inf
        self.restarts += 1
        log.info("vehicle restarted (sysid %d)", sysid)

    def _param_changed(self, name: str, value: float) -> None:
        if name == "SIM_SPEEDUP":
            self.speedup = math.inf if value <= 0 else float(value)
            self._want_rebase = True   # re-base the schedule at the next step (in the loop's thread)
            self.core.streams.release_wall_caps()   # (the answer's poll shows the client the time now)

    # ------------------------------------------------------------------------ loop
    def _rebase(self, wall: float) -> None:
        self._base_wall = wall
        self._base_sim = self.vehicle.time_s

    def step(self) -> None:
        """One wake when one is due (advance the sim to its schedule in whole navigation periods, poll
        the core), then sleep until the core has something due or input arrives. Input is handled at
        once; an answer goes out at once; input that asks for none (a GCS heartbeat) only moves the
        next wake if it made something due sooner (no extra wake, catch-up and poll for it)."""
        now = time.monotonic()
        if now >= self._wake_at or self._want_rebase or math.isinf(self.speedup):
            sleep = self.wake(now)
            self._wake_at = time.monotonic() + sleep
        got = self._service(max(0.0, self._wake_at - time.monotonic()))
        if got:
            self._wake_at = time.monotonic() + self.answer()
        if self.restart is not None and getattr(self.vehicle, "reboot_requested", False):
            self._reboot()

    def wake(self, now: float) -> float:
        """The work of one wake at monotonic time ``now``: advance the vehicle to its schedule (flat
        out: for SERVICE_PERIOD_S), poll the core and send; returns the seconds to sleep."""
        if self._base_wall is None:
            self._read_at = now           # (the loop starts now, however long ago it was built)
        if self._base_wall is None or self._want_rebase:
            self._want_rebase = False
            self._rebase(now)
        late = now - max(self._read_at, self._wake_at)   # the process did not run that long
        if late > STALL_S:
            self._stall = max(self._stall, late)
        v = self.vehicle
        chunk = self.chunk_ticks * self.dt
        speedup = self.speedup            # (a PARAM_SET of SIM_SPEEDUP may change it meanwhile)
        if math.isinf(speedup):
            deadline = now + SERVICE_PERIOD_S
            look = now + INPUT_CHECK_S
            while True:
                v.advance(FLAT_OUT_PERIODS * chunk)
                mono = time.monotonic()
                if mono >= deadline:
                    break
                if mono >= look:
                    look = mono + INPUT_CHECK_S
                    got = self._service(0.0)
                    if got and self.core.outbox.pending:
                        self.answer()
            self._poll()
            self._stall = 0.0          # (flat out there is no schedule to fall behind)
            return 0.0
        self._catch_up(now, chunk, speedup)
        self._poll()
        return self._sleep_s(chunk, speedup)

    def _poll(self) -> None:
        """Poll the core and send; the sockets read first when they waited longer than STALL_S (the
        core judges the GCS's heartbeat timeout against what has been read)."""
        gap = time.monotonic() - self._read_at
        if gap > STALL_S:
            self._stall = max(self._stall, gap)
            for _ in range(DRAIN_ROUNDS):
                if not self._service(0.0):
                    break
        self.adapter.send(self.core.poll(time.time(), self.vehicle.time_s))

    def _service(self, timeout: float) -> int:
        """Wait up to ``timeout`` for input and read it; remember when the sockets were read: the
        return of a wait that found nothing only counts up to its timeout (a wait that returns 10 s
        late, after a SIGSTOP, read none of what arrived meanwhile)."""
        t0 = time.monotonic()
        got = self.adapter.service(timeout, self.vehicle.time_s)
        t1 = time.monotonic()
        self._read_at = t1 if got else min(t1, t0 + timeout)
        return got

    def answer(self) -> float:
        """After input was fed to the core: if it asked for an answer, catch the vehicle up to the
        present, poll and send the answers at once; returns the seconds to sleep (until the core's
        next timer, which the input may have moved)."""
        v = self.vehicle
        chunk = self.chunk_ticks * self.dt
        speedup = self.speedup
        if not self.core.outbox.pending:
            return 0.0 if math.isinf(speedup) or self._base_wall is None else self._sleep_s(chunk, speedup)
        if math.isinf(speedup) or self._base_wall is None:
            self._poll()
            return 0.0
        self._catch_up(time.monotonic(), chunk, speedup)
        self._poll()
        return self._sleep_s(chunk, speedup)

    def _catch_up(self, now: float, chunk: float, speedup: float) -> None:
        """Advance the whole periods due at wall time ``now`` (at most MAX_HOLD_S of wall time)."""
        v = self.vehicle
        target = self._base_sim + (now - self._base_wall) * speedup
        due = int((target - v.time_s) / chunk + 1e-9)   # whole periods: aligned to navigation ticks
        deadline = now + MAX_HOLD_S
        done = 0
        while done < due and time.monotonic() < deadline:
            k = min(due - done, CATCH_UP_PERIODS)
            v.advance(k * chunk)
            done += k
        lag = target - v.time_s
        behind = lag > max(LAG_WARN_S, 4 * chunk)
        if behind or self._stall:      # a stall is told even when the catch-up made it good
            self._warn_lag(now, lag)
        if behind:
            self._rebase(time.monotonic())

    def _sleep_s(self, chunk: float, speedup: float) -> float:
        """Wall seconds until the core's next timer: the first navigation period at or after its
        sim time, or its wall time; between MIN_SLEEP_S and MAX_SLEEP_S."""
        v = self.vehicle
        sim_due, wall_due = self.core.next_due()
        t = v.time_s
        periods = 1 if not sim_due > t else max(1, math.ceil((sim_due - t) / chunk - 1e-9))
        mono = time.monotonic()
        at = self._base_wall + (t + periods * chunk - self._base_sim) / speedup
        if wall_due < math.inf:
            at = min(at, mono + (wall_due - time.time()))
        return min(MAX_SLEEP_S, max(MIN_SLEEP_S, at - mono))

    def _warn_lag(self, now: float, lag: float) -> None:
        stalled, self._stall = self._stall, 0.0
        if now - self._last_lag_warn < 10.0 and not stalled:
            return
        self._last_lag_warn = now
        self.lag_warnings += 1
        msg = f"Sim cannot keep pace with speedup {self.speedup:g} (behind {lag:.2f} s)"
        if stalled:
            msg = f"Sim cannot keep pace with speedup {self.speedup:g}: the process did not run for {stalled:.1f} s"
        log.warning(msg)
        self.core.statustext(msg, mav.MAV_SEVERITY_WARNING)

    def close(self) -> None:
        """Stop, flush what persists (deferred parameter saves, the signing timestamp), close the
        sockets and the telemetry log; each step runs whatever the one before did (a full disk is
        logged, never raised)."""
        self.stop()
        for step in (self.core.close, self.adapter.close, getattr(self.tlog, "close", None)):
            if step is None:
                continue
            try:
                step()
            except Exception as e:
                log.error("closing the vehicle's link: %s", e)


class _Silent:
    """The protocol core of a restarting vehicle: what arrives is lost."""

    def receive(self, *args, **kwargs) -> None:
        pass


class FanOut:
    """A protocol core in front of several: what one shared adapter receives goes to every vehicle's
    core, each at its own vehicle's sim time (every core keeps the frames addressed to it, or
    broadcast). All the vehicles of a fleet behind one UDP port, as separate MAVLink systems."""

    def __init__(self, cores):
        self.cores = list(cores)

    def use_tx_space(self, space_of) -> None:
        for core in self.cores:
            core.use_tx_space(space_of)

    def receive(self, data: bytes, peer, wall_time: float, sim_time: float, stream: bool = False) -> None:
        for core in self.cores:
            core.receive(data, peer, wall_time, core.vehicle.time_s, stream=stream)


class FleetRunner(_PacedLoop):
    """The pacing loop of several vehicles in one thread: each :class:`Runner` keeps its own schedule
    (wakes when its core has something due); all their adapters wait in one ``selector`` (build them
    with ``Adapter(..., selector=fleet_selector)``), so the thread sleeps until the earliest of them
    is due or input arrives for any. Input to a shared adapter (:class:`FanOut`) is answered by every
    vehicle behind it."""

    THREAD_NAME = "slung-sitl-fleet"

    def __init__(self, runners, selector):
        self.runners = list(runners)
        self.selector = selector
        self._by_adapter: dict = {}
        for r in self.runners:
            self._by_adapter.setdefault(id(r.adapter), []).append(r)
        self._next = [0.0] * len(self.runners)
        self._index = {id(r): i for i, r in enumerate(self.runners)}
        self._init_loop()

    def step(self) -> None:
        """Wake every runner that is due, then sleep until the next is due or input arrives."""
        now = time.monotonic()
        nxt = self._next
        for i, r in enumerate(self.runners):
            if nxt[i] <= now:
                nxt[i] = time.monotonic() + r.wake(time.monotonic())
        timeout = max(0.0, min(nxt) - time.monotonic()) if nxt else MAX_SLEEP_S
        wait = min(MAX_SLEEP_S, timeout)
        t0 = time.monotonic()
        try:
            events = self.selector.select(wait)
        except (OSError, ValueError):
            return
        read_at = time.monotonic() if events else min(time.monotonic(), t0 + wait)   # (see Runner._service)
        for r in self.runners:
            r._read_at = read_at
        touched = {}
        for key, mask in events:
            adapter = key.data[0]
            group = self._by_adapter.get(id(adapter), ())
            if adapter.handle(key, mask, group[0].vehicle.time_s if group else 0.0):
                for r in group:
                    touched[id(r)] = r
        for r in touched.values():
            self._next[self._index[id(r)]] = time.monotonic() + r.answer()

    def close(self) -> None:
        self.stop()
        for r in self.runners:
            r.close()
        self.selector.close()
