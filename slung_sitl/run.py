"""``slung-sitl run``: the emulated vehicle on the network (the application's composition root).

Builds the vehicle (:func:`autopilot.sitl.build_vehicle`), loads every numerical kernel (compiling them
on a first start) *before* the link opens, puts the vehicle behind the MAVLink bridge
(:class:`gcs_bridge.runner.Runner`: protocol core, UDP outputs / TCP server, pacing to the wall clock),
gives it its onboard log (:func:`attach_onboard_log`: DataFlash logs in ``STATE_DIR/logs``, written by
a thread off the flight loop, downloaded by the GCSs through the bridge) and hooks a flight-report writer (:mod:`slung_sitl.report`, in a worker
process, off the flight loop) to the end of every flight. Runs until ``--duration`` wall seconds have
passed, Ctrl-C or SIGTERM.
"""
from __future__ import annotations

import logging
import math
import multiprocessing
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor, wait

from autopilot.control import table
from autopilot.onboard_log import OnboardLog
from autopilot.sitl import build_vehicle as _build_vehicle
from autopilot.sitl import restart as _restart
from gcs_bridge.adapter import DEFAULT_OUTS, MAX_TCP_CLIENTS, instance_ports, parse_allow, parse_out
from gcs_bridge.dataflash.store import LogStore
from gcs_bridge.dataflash.writer import DataflashLog
from gcs_bridge.signing import signing_key_from_passphrase
from gcs_bridge.runner import Runner, parse_speedup
from gcs_bridge.tlog import TlogWriter
from slung_sitl.locations import locations, parse_home
from slung_sitl.report import write_report
from slung_sitl.warmup import warm_up

log = logging.getLogger(__name__)


def configure(p) -> None:
    p.add_argument("--config", metavar="FILE", help="emulator configuration YAML (default: embedded)")
    p.add_argument("--controller", choices=table.names(), default=None,
                   help="attitude/altitude controller (default: CTRL_TYPE of the state dir / --config, else adrc)")
    p.add_argument("--speedup", default=None, metavar="X|max",
                   help="simulation speed / wall clock (default: SIM_SPEEDUP of the state dir / --config, else 1)")
    p.add_argument("--out", action="append", metavar="udp:HOST:PORT", default=None,
                   help="UDP output (repeatable; replaces the defaults 127.0.0.1:14550 and :14540)")
    p.add_argument("--tcp", type=int, metavar="PORT", default=None, help="also serve MAVLink on TCP PORT (like SITL 5760)")
    p.add_argument("--tcp-clients", type=int, metavar="N", default=MAX_TCP_CLIENTS,
                   help=f"TCP clients served at once (default {MAX_TCP_CLIENTS}; one more is refused)")
    p.add_argument("--instance", "-I", type=int, default=0, metavar="N",
                   help="add 10*N to every port; sysid N+1 unless SYSID_THISMAV is set (state dir / --config)")
    p.add_argument("--home", "-L", metavar="LAT,LON,ALT,HDG|NAME", default=None,
                   help="home / EKF origin (deg, deg, m AMSL, deg), or a name of ArduPilot's locations.txt "
                        "(CMAC, ...; sim_vehicle.py -L) or RoundPond (the embedded site)")
    p.add_argument("--list-locations", action="store_true", help="list the names --home takes and exit")
    p.add_argument("--seed", type=int, default=None,
                   help="random seed of the sensor noise and environment (default: the config's sim.seed, else 0)")
    p.add_argument("--tlog", metavar="PATH", default=None, help="write every frame sent and received to PATH (.tlog)")
    p.add_argument("--state-dir", metavar="DIR", default=None, help="where parameters (and state) persist")
    p.add_argument("--signing-passphrase", metavar="TEXT", default=None,
                   help="enable MAVLink 2 signing with key sha256(TEXT) (as MAVProxy 'signing setup TEXT')")
    p.add_argument("--allow", action="append", metavar="HOST[/PREFIX]", default=[],
                   help="also accept MAVLink from this address or network (repeatable; by default only the "
                        "hosts of the --out outputs and, for TCP, the loopback are heard)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S wall seconds")
    p.add_argument("--report-dir", metavar="DIR", default=None,
                   help="where each flight's report goes (JSON, Markdown, PNG; default STATE_DIR/reports "
                        "or ./reports)")


def build_vehicle(args, stored: dict | None = None):
    """The flying vehicle of the ``run`` arguments (configuration, controller, seed, home, state). A
    command-line option overrides the configuration only when it is given; the system id is
    SYSID_THISMAV as stored (state dir) or configured, at its default ``--instance`` + 1 (ArduPilot's
    ``-I N``); a SYSID_THISMAV set over MAVLink is stored and used from the next start (or restart:
    ``stored``, the values a vehicle without a state dir keeps, :func:`autopilot.sitl.restart`)."""
    v = _build_vehicle(config_path=args.config, controller=args.controller, seed=args.seed,
                       home=parse_home(args.home), state_dir=args.state_dir, stored=stored)
    d = v.params.definition("SYSID_THISMAV")
    if int(v.params["SYSID_THISMAV"]) == int(d.default) and args.instance:
        v.params.set("SYSID_THISMAV", args.instance + 1, persist=False)
    return v


def speedup_of(args, vehicle) -> float:
    """``--speedup`` if given, else the vehicle's SIM_SPEEDUP (0 = as fast as possible)."""
    if args.speedup is not None:
        return parse_speedup(args.speedup)
    v = float(vehicle.params["SIM_SPEEDUP"])
    return parse_speedup("max" if v <= 0 else v)


class FlightReportWriter:
    """A vehicle flight-end hook writing ``flight-N.{png,md,json}`` (atomically, the JSON last) into
    ``report_dir`` **off the flight loop**: in a worker process (rendering the figure takes 0.5-3 s, which
    in the loop paused telemetry), one report after the other. :meth:`close` waits for the pending ones.
    A report that cannot be written is said on the console and to ``on_fault(what, text | None,
    cleared)`` (the vehicle's storage health, :meth:`gcs_bridge.storage.StorageHealth.report`: the GCS
    gets a STATUSTEXT and SYS_STATUS's LOGGING bit; the next report written clears it)."""

    def __init__(self, report_dir, on_fault=None):
        self.report_dir = report_dir
        self.count = 0
        self._pool: ProcessPoolExecutor | None = None
        self.pending: list = []
        self.on_fault = on_fault

    def __call__(self, vehicle, rec, summary) -> None:
        self.count += 1
        env = vehicle.config.environment
        kwargs = dict(stem=f"flight-{self.count}", water_polys=[tuple(map(tuple, w.polygon)) for w in env.water],
                      water_surface=env.water[0].surface_z if env.water else None,
                      title=f"slung-sitl flight {self.count} ({summary.get('controller')})")
        if self._pool is None:   # spawned, not forked: the flight loop's threads stay out of the worker
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        fut = self._pool.submit(write_report, rec, self.report_dir, summary, **kwargs)
        fut.add_done_callback(self._done)
        self.pending.append(fut)

    def _done(self, fut) -> None:
        """(In a thread of the pool.)"""
        try:
            paths = fut.result()
        except Exception as e:  # a report that cannot be written must not stop the vehicle
            why = getattr(e, "strerror", None) or e
            log.warning("could not write the flight report: %s", e)
            print(f"slung-sitl: flight report not written: {e}", flush=True)
            self._tell(f"Flight report not written: {getattr(e, 'filename', None) or self.report_dir}: {why}")
            return
        log.info("flight report: %s", paths["md"])
        print(f"slung-sitl: flight report {paths['json']}", flush=True)
        self._tell(None)

    def _tell(self, text) -> None:
        if self.on_fault is not None:
            try:
                self.on_fault("report", text, "Flight report written")
            except Exception:
                pass

    def close(self, timeout: float = 60.0) -> None:
        """Wait (at most ``timeout`` s) for the reports still being written, then stop the worker."""
        if self._pool is None:
            return
        wait(self.pending, timeout=timeout)
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None


def flight_report_writer(report_dir, on_fault=None) -> FlightReportWriter:
    return FlightReportWriter(report_dir, on_fault)


def log_store(vehicle, folder) -> LogStore:
    """The log folder of ``vehicle`` (LOG_MAX_FILES logs): what its writer writes and the GCSs download."""
    return LogStore(folder, max_files=int(vehicle.params["LOG_MAX_FILES"]))


def attach_onboard_log(vehicle, folder, epoch: float | None = None, store: LogStore | None = None) -> DataflashLog:
    """Give ``vehicle`` its onboard log: DataFlash logs in ``folder`` (LOG_MAX_FILES of them; ``store``:
    its :func:`log_store` when made already), dated from ``epoch`` (UTC s since 1970 at simulation time
    0; None: undated). Returns the writer: call :func:`detach_onboard_log` when the vehicle stops."""
    sink = DataflashLog(folder, max_files=int(vehicle.params["LOG_MAX_FILES"]), epoch=epoch, store=store)
    vehicle.onboard_log = OnboardLog(vehicle, sink)
    return sink


def detach_onboard_log(vehicle, sink: DataflashLog, timeout: float = 30.0) -> None:
    """Close the open log (its last block written) and stop the writer."""
    vehicle.onboard_log.close()
    sink.shutdown(timeout)


def run(args) -> int:
    if args.list_locations:
        for name, loc in sorted(locations().items(), key=lambda kv: kv[0].lower()):
            print(f"{name}={loc}")
        return 0
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        outs = [parse_out(o) for o in args.out] if args.out else list(DEFAULT_OUTS)
        if args.speedup is not None:
            parse_speedup(args.speedup)
        if args.tcp_clients < 1:
            raise ValueError(f"--tcp-clients {args.tcp_clients}: at least 1")
        parse_home(args.home)
        allow = [parse_allow(a) for a in args.allow]
    except ValueError as e:
        print(f"slung-sitl run: {e}")
        return 2
    outs, tcp = instance_ports(outs, args.tcp, args.instance)
    vehicle = build_vehicle(args)   # a bad --config is a ConfigError: one line, exit 2 (slung_sitl.cli)
    sysid = int(vehicle.params["SYSID_THISMAV"])
    speedup = speedup_of(args, vehicle)
    # every kernel compiled (or loaded from the cache) before the link opens: a first start after an
    # install compiles for up to a minute, and mid-flight that silenced the link
    print("slung-sitl: loading the numerical kernels (compiled once after an install: up to a minute)",
          flush=True)
    t0 = time.perf_counter()
    warm_up()
    print(f"slung-sitl: kernels ready ({time.perf_counter() - t0:.1f} s)", flush=True)
    key = signing_key_from_passphrase(args.signing_passphrase) if args.signing_passphrase else None
    signing_path = f"{args.state_dir}/signing.json" if (key is not None and args.state_dir) else None
    tlog = None
    log_dir = f"{args.state_dir}/logs" if args.state_dir else "logs"
    store = log_store(vehicle, log_dir)     # (written by the onboard log, served by the log download)
    try:
        tlog = TlogWriter(args.tlog) if args.tlog else None
        runner = Runner(vehicle, speedup=speedup, outs=outs, tcp_port=tcp, sysid=sysid, tlog=tlog,
                        signing_key=key, signing_path=signing_path, allow=allow, tcp_clients=args.tcp_clients,
                        restart=lambda old: _restart(old, lambda stored: build_vehicle(args, stored)),
                        logs=store)
    except (ValueError, OSError) as e:   # a busy --tcp port, an output no interface reaches, a bad --tlog
        if tlog is not None:
            tlog.close()
        print(f"slung-sitl run: {getattr(e, 'strerror', None) or e}", file=sys.stderr)
        return 2
    exposed = runner.adapter.exposure()
    if exposed and key is None:
        print(f"slung-sitl: WARNING: reachable from other hosts ({', '.join(exposed)}) WITHOUT SIGNING: "
              f"anyone there can arm the vehicle and change its parameters; use --signing-passphrase",
              flush=True)
        log.warning("reachable from %s without signing", ", ".join(exposed))
    report_dir = args.report_dir or (f"{args.state_dir}/reports" if args.state_dir else "reports")
    reports = flight_report_writer(report_dir, runner.core.storage.report)
    vehicle.flight_end_hooks.append(reports)
    # the logs are dated as ArduPilot SITL's: simulation time 0 is the wall clock's now
    logs = attach_onboard_log(vehicle, log_dir, epoch=time.time() - vehicle.time_s, store=store)
    print(f"slung-sitl: onboard logs (one per flight) in {log_dir}", flush=True)

    def _terminate(signum, frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not in the main thread
        pass
    o = vehicle.origin
    print(f"slung-sitl: sysid {sysid}, UDP out {', '.join(f'{h}:{p}' for h, p in outs)}"
          + (f", TCP 127.0.0.1:{tcp}" if tcp else "") + f", speedup {'max' if math.isinf(speedup) else f'{speedup:g}'}"
          + f", home {o.lat0:.7f},{o.lon0:.7f},{o.alt0:g} m", flush=True)
    try:
        runner.run_until(timeout_wall=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        for close in (runner.close, lambda: detach_onboard_log(vehicle, logs), reports.close):
            try:                                      # each whatever the other did (a full disk is said, not raised)
                close()
            except KeyboardInterrupt:
                pass
            except Exception as e:
                log.error("at exit: %s", e)
                print(f"slung-sitl: at exit: {e}", file=sys.stderr, flush=True)
    return 0
