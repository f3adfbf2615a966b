"""``slung-sitl run``: the emulated vehicle on the network (the application's composition root).

Builds the vehicle (:func:`autopilot.sitl.build_vehicle`), puts it behind the MAVLink bridge
(:class:`gcs_bridge.runner.Runner`: protocol core, UDP outputs / TCP server, pacing to the wall clock)
and hooks a flight-report writer (:mod:`slung_sitl.report`) to the end of every flight. Runs until
``--duration`` wall seconds have passed, Ctrl-C or SIGTERM.
"""
from __future__ import annotations

import logging
import math
import signal

from autopilot.control import table
from autopilot.sitl import build_vehicle as _build_vehicle
from gcs_bridge.adapter import DEFAULT_OUTS, instance_ports, parse_out
from gcs_bridge.outbox import signing_key_from_passphrase
from gcs_bridge.runner import Runner, parse_speedup
from gcs_bridge.tlog import TlogWriter
from slung_sitl.report import write_report

log = logging.getLogger(__name__)


def configure(p) -> None:
    p.add_argument("--config", metavar="FILE", help="emulator configuration YAML (default: embedded)")
    p.add_argument("--controller", choices=table.names(), default="adrc", help="attitude/altitude controller")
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


def parse_home(s: str | None):
    """``LAT,LON,ALT[,HDG]`` (deg, deg, m AMSL, deg) -> a 4-tuple, or None for no ``--home``."""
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


def build_vehicle(args):
    """The flying vehicle of the ``run`` arguments (configuration, controller, seed, home, state, sysid)."""
    return _build_vehicle(config_path=args.config, controller=args.controller, seed=args.seed,
                          home=parse_home(args.home), state_dir=args.state_dir, sysid=args.instance + 1)


def flight_report_writer(report_dir):
    """A vehicle flight-end hook writing ``flight-N.{json,md,png}`` (atomically) into ``report_dir``."""
    count = [0]

    def hook(vehicle, rec, summary):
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
