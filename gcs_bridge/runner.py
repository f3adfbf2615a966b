"""``slung-sitl run``: the emulated vehicle on the network, and the reusable pacing loop.

The simulation advances in whole control ticks (``vehicle.advance(dt)``) paced to the wall clock
times ``speedup``; with ``--speedup max`` it runs as fast as it can, still servicing the sockets
every few milliseconds. When it cannot keep pace it says so (log and STATUSTEXT, at most every 10 s)
and re-bases its schedule instead of trying to catch up with a burst.
"""
from __future__ import annotations

import hashlib
import logging
import math
import threading
import time

log = logging.getLogger(__name__)

SERVICE_PERIOD_S = 0.005   # wall time between socket services when running flat out
LAG_WARN_S = 0.25          # sim seconds behind schedule before we call it "cannot keep pace"


def configure(p) -> None:
    p.add_argument("--config", metavar="FILE", help="emulator configuration YAML (default: embedded)")
    p.add_argument("--controller", choices=("adrc", "pid"), default="adrc", help="attitude/altitude controller")
    p.add_argument("--speedup", default="1", metavar="X|max", help="simulation speed / wall clock (default 1)")
    p.add_argument("--out", action="append", metavar="udp:HOST:PORT", default=None,
                   help="UDP output (repeatable; replaces the defaults 127.0.0.1:14550 and :14540)")
    p.add_argument("--tcp", type=int, metavar="PORT", default=None, help="also serve MAVLink on TCP PORT (like SITL 5760)")
    p.add_argument("--instance", "-I", type=int, default=0, metavar="N", help="add 10*N to every port, sysid N+1")
    p.add_argument("--home", metavar="LAT,LON,ALT,HDG", default=None, help="home / EKF origin (deg, deg, m AMSL, deg)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the sensor noise and environment")
    p.add_argument("--tlog", metavar="PATH", default=None, help="write every frame sent and received to PATH (.tlog)")
    p.add_argument("--state-dir", metavar="DIR", default=None, help="where parameters (and state) persist")
    p.add_argument("--signing-passphrase", metavar="TEXT", default=None,
                   help="enable MAVLink 2 signing with key sha256(TEXT) (as MAVProxy 'signing setup TEXT')")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S wall seconds")
    p.add_argument("--report-dir", metavar="DIR", default=None,
                   help="where each flight's report goes (JSON, Markdown, PNG; default STATE_DIR/reports "
                        "or ./reports)")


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


def parse_home(s: str | None):
    if not s:
        return None
    parts = [float(x) for x in s.split(",")]
    if len(parts) == 3:
        parts.append(0.0)
    if len(parts) != 4 or not all(math.isfinite(x) for x in parts):
        raise ValueError("--home expects LAT,LON,ALT,HDG")
    lat, lon, alt, hdg = parts
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError("--home latitude/longitude out of range")
    return (lat, lon, alt, hdg)


def signing_key_from_passphrase(text: str) -> bytes:
    return hashlib.sha256(text.encode("utf-8")).digest()


def control_dt(vehicle) -> float:
    for name in ("control_dt", "dt_s", "tick_s"):
        v = getattr(vehicle, name, None)
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    return 0.01


class Runner:
    """The pacing loop: vehicle + MavlinkCore + Adapter. Use :meth:`run_until` in the calling thread,
    or :meth:`start` / :meth:`stop` for a background thread (tests)."""

    def __init__(self, vehicle, core=None, adapter=None, speedup=1.0, outs=None, tcp_port=None,
                 sysid: int = 1, tlog=None, signing_key=None):
        from gcs_bridge.adapter import DEFAULT_OUTS, Adapter
        from gcs_bridge.core import MavlinkCore

        self.vehicle = vehicle
        self.tlog = tlog
        if core is None:
            core = MavlinkCore(vehicle, sysid=sysid, origin=vehicle.origin, signing_key=signing_key,
                               frame_sink=tlog)
        self.core = core
        if adapter is None:
            adapter = Adapter(core, outs=DEFAULT_OUTS if outs is None else outs, tcp_port=tcp_port)
        self.adapter = adapter
        self.speedup = parse_speedup(speedup)
        # SIM_SPEEDUP mirrors the pace and a PARAM_SET of it changes the pace live (0 = max)
        params = getattr(vehicle, "params", None)
        if params is not None and hasattr(params, "on_change") and "SIM_SPEEDUP" in params:
            params.set("SIM_SPEEDUP", 0.0 if math.isinf(self.speedup) else min(self.speedup, 1000.0), persist=False)
            params.on_change(self._param_changed)
        self.dt = control_dt(vehicle)
        # advance in navigation periods where possible: the vehicle runs all control ticks of a period
        # in one fused call (autopilot.fastloop)
        nav = getattr(vehicle, "nav_dt", None)
        self.chunk_ticks = max(1, int(round(nav / self.dt))) if isinstance(nav, (int, float)) and nav > 0 else 1
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._base_wall = None
        self._base_sim = None
        self._last_lag_warn = -math.inf
        self.lag_warnings = 0
        self.error: BaseException | None = None

    def _param_changed(self, name: str, value: float) -> None:
        if name == "SIM_SPEEDUP":
            self.speedup = math.inf if value <= 0 else float(value)
            self._base_wall = None   # re-base the schedule at the next step

    # ------------------------------------------------------------------------ loop
    def _rebase(self, wall: float) -> None:
        self._base_wall = wall
        self._base_sim = self.vehicle.time_s

    def step(self) -> None:
        """One iteration: advance the sim to its schedule, exchange frames, wait for input."""
        now = time.monotonic()
        if self._base_wall is None:
            self._rebase(now)
        v = self.vehicle
        if math.isinf(self.speedup):
            deadline = now + SERVICE_PERIOD_S
            chunk = self.chunk_ticks * self.dt
            while time.monotonic() < deadline:
                v.advance(chunk)
            timeout = 0.0
        else:
            target = self._base_sim + (now - self._base_wall) * self.speedup
            n = int((target - v.time_s) / self.dt + 1e-9)
            deadline = now + 0.05  # never hold the sockets longer than 50 ms
            done = 0
            while done < n and time.monotonic() < deadline:
                k = min(n - done, self.chunk_ticks)
                v.advance(k * self.dt)
                done += k
            lag = target - v.time_s
            if lag > max(LAG_WARN_S, 4 * self.dt):
                self._warn_lag(now, lag)
                self._rebase(time.monotonic())
            next_tick_wall = self._base_wall + (v.time_s + self.dt - self._base_sim) / self.speedup
            timeout = max(0.0, min(0.02, next_tick_wall - time.monotonic()))
        self.adapter.send(self.core.poll(time.time(), v.time_s))
        self.adapter.service(timeout, v.time_s)
        self.adapter.send(self.core.poll(time.time(), v.time_s))

    def _warn_lag(self, now: float, lag: float) -> None:
        if now - self._last_lag_warn < 10.0:
            return
        self._last_lag_warn = now
        self.lag_warnings += 1
        msg = f"Sim cannot keep pace with speedup {self.speedup:g} (behind {lag:.2f} s)"
        log.warning(msg)
        try:
            from pymavlink.dialects.v20 import ardupilotmega as mav
            self.core.statustext(msg, mav.MAV_SEVERITY_WARNING)
        except Exception:  # pragma: no cover
            pass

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

    def start(self) -> "Runner":
        """Run the loop in a background (daemon) thread."""
        self._stop.clear()

        def _main():
            try:
                self.run_until()
            except BaseException as e:  # surfaced to tests through .error
                self.error = e
                log.exception("runner stopped by an error")

        self._thread = threading.Thread(target=_main, name="slung-sitl-runner", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def close(self) -> None:
        self.stop()
        self.adapter.close()
        if self.tlog is not None:
            self.tlog.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def build_vehicle(args):
    """The real vehicle (``autopilot.sitl``), imported lazily."""
    from autopilot.sitl import build_vehicle as _build

    return _build(config_path=args.config, controller=args.controller, seed=args.seed,
                  home=parse_home(args.home), state_dir=args.state_dir, sysid=args.instance + 1)


def flight_report_writer(report_dir):
    """A vehicle flight-end hook writing ``flight-N.{json,md,png}`` (atomically) into ``report_dir``."""
    count = [0]

    def hook(vehicle, rec, summary):
        from slung_sitl.report import write_report

        count[0] += 1
        env = vehicle.config.environment
        try:
            paths = write_report(rec, report_dir, summary, stem=f"flight-{count[0]}",
                                 water_polys=[w.polygon for w in env.water],
                                 water_surface=env.water[0].surface_z if env.water else None,
                                 title=f"slung-sitl flight {count[0]} ({summary.get('controller')})")
            log.info("flight report: %s", paths["md"])
            print(f"slung-sitl: flight report {paths['json']}", flush=True)
        except OSError as e:  # a report that cannot be written must not stop the vehicle
            log.warning("could not write the flight report: %s", e)
    return hook


def run(args) -> int:
    from gcs_bridge.adapter import DEFAULT_OUTS, instance_ports, parse_out
    from gcs_bridge.tlog import TlogWriter

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        outs = [parse_out(o) for o in args.out] if args.out else list(DEFAULT_OUTS)
        speedup = parse_speedup(args.speedup)
        parse_home(args.home)
    except ValueError as e:
        print(f"slung-sitl run: {e}")
        return 2
    outs, tcp = instance_ports(outs, args.tcp, args.instance)
    sysid = args.instance + 1
    vehicle = build_vehicle(args)
    tlog = TlogWriter(args.tlog) if args.tlog else None
    key = signing_key_from_passphrase(args.signing_passphrase) if args.signing_passphrase else None
    runner = Runner(vehicle, speedup=speedup, outs=outs, tcp_port=tcp, sysid=sysid, tlog=tlog, signing_key=key)
    report_dir = args.report_dir or (f"{args.state_dir}/reports" if args.state_dir else "reports")
    vehicle.flight_end_hooks.append(flight_report_writer(report_dir))
    import signal

    def _terminate(signum, frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not in the main thread
        pass
    print(f"slung-sitl: sysid {sysid}, UDP out {', '.join(f'{h}:{p}' for h, p in outs)}"
          + (f", TCP 127.0.0.1:{tcp}" if tcp else "") + f", speedup {args.speedup}", flush=True)
    try:
        runner.run_until(timeout_wall=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        runner.close()
    return 0
