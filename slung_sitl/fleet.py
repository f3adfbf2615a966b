"""``slung-sitl fleet --count N``: N emulated vehicles at once, each flown by its own GCS connection.

ArduPilot's multi-instance convention (``sim_vehicle.py -I N`` / ``--count``): instance ``i``
(0, 1, ...; from ``--first-instance``) is MAVLink system ``i + 1`` with every port + 10 i (UDP outputs
14550 + 10 i and 14540 + 10 i, ``--tcp`` 5760 + 10 i), its own state dir ``STATE_DIR/instance-i``
(parameters, mission, flight reports), its own seed ``SEED + i`` and flight reports in its state dir.
With ``--shared-port`` every vehicle sends from one UDP socket to the same outputs (no port offset) and
hears everything sent to it, each answering as its own system: QGroundControl's multi-vehicle view
on one link.

Layout (measured, docs/performance.md): all vehicles of one process run in one thread, in one
:class:`gcs_bridge.runner.FleetRunner` (each vehicle wakes only when something is due, one
``select`` for all); ``--processes P`` splits the instances over P child processes (not with
``--shared-port``). Flight reports are written by a background thread so that one vehicle's report
never stalls the others.
"""
from __future__ import annotations

import logging
import queue
import selectors
import signal
import subprocess
import sys
import threading
from pathlib import Path

from autopilot.sitl import build_vehicle
from gcs_bridge.adapter import DEFAULT_OUTS, Adapter, instance_ports, parse_out
from gcs_bridge.core import MavlinkCore
from gcs_bridge.signing import signing_key_from_passphrase
from gcs_bridge.runner import FanOut, FleetRunner, Runner, parse_speedup
from slung_sitl.report import write_report
from slung_sitl.run import parse_home

log = logging.getLogger(__name__)

MAX_COUNT = 250          # sysids 1..250 (251..255 are GCS ids by convention; +100 is the canister)


def configure(p) -> None:
    p.add_argument("--count", "-n", type=int, default=2, metavar="N", help="number of vehicles (default 2)")
    p.add_argument("--first-instance", type=int, default=0, metavar="I",
                   help="instance number of the first vehicle (sysid I+1, ports +10*I)")
    p.add_argument("--processes", type=int, default=1, metavar="P",
                   help="split the vehicles over P processes (default 1: one loop for all)")
    p.add_argument("--shared-port", action="store_true",
                   help="all vehicles behind one UDP socket to the same outputs, as separate systems "
                        "(QGC multi-vehicle view)")
    p.add_argument("--config", metavar="FILE", help="emulator configuration YAML of every vehicle (default: embedded)")
    p.add_argument("--controller", choices=("adrc", "pid"), default="adrc")
    p.add_argument("--speedup", default="1", metavar="X|max", help="simulation speed / wall clock (default 1)")
    p.add_argument("--out", action="append", metavar="udp:HOST:PORT", default=None,
                   help="UDP output of instance 0 (repeatable; default 127.0.0.1:14550 and :14540); "
                        "instance i uses PORT + 10 i")
    p.add_argument("--tcp", type=int, metavar="PORT", default=None, help="TCP server of instance 0 (+10 i)")
    p.add_argument("--home", "-L", metavar="LAT,LON,ALT,HDG|NAME", default=None,
                   help="home of every vehicle (or a name: slung-sitl run --list-locations)")
    p.add_argument("--seed", type=int, default=0, help="seed of instance 0 (instance i: SEED + i)")
    p.add_argument("--state-dir", metavar="DIR", default="fleet",
                   help="instance i keeps its parameters, mission and reports in DIR/instance-i (default ./fleet)")
    p.add_argument("--signing-passphrase", metavar="TEXT", default=None, help="MAVLink 2 signing for every vehicle")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S wall seconds")


class ReportWriter:
    """Writes flight reports in a background thread, in order (a vehicle's hook only queues)."""

    def __init__(self):
        self._q: queue.Queue = queue.Queue()
        self.written: list[dict] = []
        self._thread = threading.Thread(target=self._main, name="slung-sitl-reports", daemon=True)
        self._thread.start()

    def hook(self, report_dir, label: str):
        """A vehicle flight-end hook queueing ``flight-N`` of this vehicle for ``report_dir``."""
        count = [0]

        def on_flight_end(vehicle, rec, summary):
            count[0] += 1
            env = vehicle.config.environment
            self._q.put((rec, Path(report_dir), dict(summary), f"flight-{count[0]}",
                         [w.polygon for w in env.water], env.water[0].surface_z if env.water else None,
                         f"slung-sitl {label} flight {count[0]} ({summary.get('controller')})"))
        return on_flight_end

    def _main(self) -> None:
        while True:
            job = self._q.get()
            if job is None:
                return
            rec, d, summary, stem, polys, surface, title = job
            try:
                paths = write_report(rec, d, summary, stem=stem, water_polys=polys, water_surface=surface,
                                     title=title)
                self.written.append(paths)
                print(f"slung-sitl: flight report {paths['json']}", flush=True)
            except OSError as e:  # a report that cannot be written must not stop the fleet
                log.warning("could not write the flight report: %s", e)

    def close(self, timeout: float = 60.0) -> None:
        """Write what is queued, then stop."""
        self._q.put(None)
        self._thread.join(timeout)


class Fleet:
    """``count`` vehicles (instances ``first`` ..) in one :class:`FleetRunner`. ``outs``/``tcp_port``
    are instance 0's (instance i adds 10 i) unless ``shared_port``: then one adapter with ``outs``
    for all. Each vehicle: sysid i + 1, seed ``seed`` + i, state dir ``state_dir``/instance-i."""

    def __init__(self, count: int, first: int = 0, outs=DEFAULT_OUTS, tcp_port: int | None = None,
                 shared_port: bool = False, speedup=1.0, controller: str = "adrc", seed: int = 0,
                 home=None, state_dir="fleet", signing_key: bytes | None = None, config_path=None,
                 reports: bool = True):
        if not 1 <= count or first < 0 or first + count > MAX_COUNT:
            raise ValueError(f"instances {first}..{first + count - 1} out of range: at most {MAX_COUNT} "
                             f"vehicles (sysid 1..{MAX_COUNT})")
        self.selector = selectors.DefaultSelector()
        self.reports = ReportWriter() if reports else None
        self.vehicles, self.runners, self.instances = [], [], []
        cores = []
        for i in range(first, first + count):
            d = Path(state_dir) / f"instance-{i}"
            d.mkdir(parents=True, exist_ok=True)
            v = build_vehicle(config_path=config_path, controller=controller, seed=seed + i, home=home,
                              state_dir=d, sysid=i + 1)
            if self.reports is not None:
                v.flight_end_hooks.append(self.reports.hook(d / "reports", f"instance {i}"))
            cores.append(MavlinkCore(v, sysid=i + 1, origin=v.origin, signing_key=signing_key))
            self.vehicles.append(v)
            self.instances.append(i)
        shared = Adapter(FanOut(cores), outs=outs, tcp_port=tcp_port, selector=self.selector) if shared_port else None
        self.ports = []
        for i, v, core in zip(self.instances, self.vehicles, cores):
            if shared is None:
                o, t = instance_ports(outs, tcp_port, i)
                adapter = Adapter(core, outs=o, tcp_port=t, selector=self.selector)
                self.ports.append((o, t))
            else:
                adapter = shared
                self.ports.append((list(outs), tcp_port))
            self.runners.append(Runner(v, core=core, adapter=adapter, speedup=speedup))
        self.loop = FleetRunner(self.runners, self.selector)

    def run_until(self, predicate=None, timeout_wall: float | None = None) -> bool:
        return self.loop.run_until(predicate, timeout_wall)

    def start(self) -> "Fleet":
        self.loop.start()
        return self

    def close(self) -> None:
        self.loop.close()
        if self.reports is not None:
            self.reports.close()


def _child_argv(args, first: int, count: int) -> list[str]:
    argv = [sys.executable, "-m", "slung_sitl.cli", "fleet", "--count", str(count), "--first-instance", str(first),
            "--controller", args.controller, "--speedup", str(args.speedup), "--seed", str(args.seed),
            "--state-dir", str(args.state_dir)]
    for o in args.out or ():
        argv += ["--out", o]
    for flag, val in (("--tcp", args.tcp), ("--home", args.home), ("--signing-passphrase", args.signing_passphrase),
                      ("--duration", args.duration), ("--config", args.config)):
        if val is not None:
            argv += [flag, str(val)]
    return argv


def _run_processes(args) -> int:
    """Split the instances over ``args.processes`` children and wait for them."""
    n, p = args.count, max(1, min(args.processes, args.count))
    sizes = [n // p + (1 if k < n % p else 0) for k in range(p)]
    procs, first = [], args.first_instance
    for size in sizes:
        procs.append(subprocess.Popen(_child_argv(args, first, size), stdin=subprocess.DEVNULL))
        first += size

    def _terminate(signum, frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, _terminate)
    except ValueError:
        pass
    try:
        return max(proc.wait() for proc in procs)
    except KeyboardInterrupt:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        return 0


def run(args) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        outs = [parse_out(o) for o in args.out] if args.out else list(DEFAULT_OUTS)
        speedup = parse_speedup(args.speedup)
        home = parse_home(args.home)
        if args.count < 1 or args.first_instance < 0 or args.first_instance + args.count > MAX_COUNT:
            raise ValueError(f"--count {args.count} from instance {args.first_instance}: at most {MAX_COUNT} "
                             f"vehicles in all")
        if args.processes < 1:
            raise ValueError("--processes must be >= 1")
        if args.shared_port and args.processes > 1:
            raise ValueError("--shared-port puts every vehicle behind one socket: it needs --processes 1")
    except ValueError as e:
        print(f"slung-sitl fleet: {e}")
        return 2
    if args.processes > 1:
        return _run_processes(args)
    key = signing_key_from_passphrase(args.signing_passphrase) if args.signing_passphrase else None
    fleet = Fleet(args.count, args.first_instance, outs=outs, tcp_port=args.tcp, shared_port=args.shared_port,
                  speedup=speedup, controller=args.controller, seed=args.seed, home=home,
                  state_dir=args.state_dir, signing_key=key, config_path=args.config)

    def _terminate(signum, frame):
        raise KeyboardInterrupt
    try:
        signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not in the main thread
        pass
    for i, (o, t) in zip(fleet.instances, fleet.ports):
        print(f"slung-sitl fleet: instance {i}: sysid {i + 1}, UDP out {', '.join(f'{h}:{p}' for h, p in o)}"
              + (f", TCP 127.0.0.1:{t}" if t else "") + f", state {Path(args.state_dir) / f'instance-{i}'}",
              flush=True)
    print(f"slung-sitl fleet: {args.count} vehicle{'s' if args.count != 1 else ''}, speedup {args.speedup}"
          + (", one shared UDP port" if args.shared_port else ""), flush=True)
    try:
        fleet.run_until(timeout_wall=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        fleet.close()
    return 0
