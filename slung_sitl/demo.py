"""``slung-sitl demo``: the vehicle (``slung-sitl run`` in its own process) and a built-in pymavlink
ground client, talking over real UDP.

The client uploads the built-in sampling mission, switches to GUIDED, arms, starts the mission with
MAV_CMD_MISSION_START (as QGC and MAVProxy do with ArduCopter), prints a live phase line, and reads
back the flight report the vehicle writes when it disarms. Exit status 0 only if a sample came home
and the vehicle landed and disarmed within 1 m of home.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from autopilot.control import table
from mission.builtin import builtin_mission_items
from slung_sitl.report import markdown
from slung_sitl.testing import SitlError, SitlVehicle, VehicleStartError, mavlink

FLIGHT_LIMIT_SIM_S = 3600.0   # simulated s a demo flight may last (the wall-clock limit is --timeout)


def configure(p) -> None:
    p.add_argument("--controller", choices=table.names(), default="adrc")
    p.add_argument("--speedup", default="max", metavar="max|X", help="simulation speed (default max)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", metavar="FILE", default=None)
    p.add_argument("--out", metavar="DIR", default="demo-report", help="where the flight report goes")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit (s)")
    p.add_argument("--quiet", action="store_true")


def fly_mission(items=None, controller="adrc", speedup="max", seed=0, config=None, out_dir="demo-report",
                timeout=600.0, quiet=False, params=None, on_text=None, fence=None) -> dict:
    """Fly ``items`` (default: the built-in sampling mission) through a real UDP link. Returns
    ``ok``, ``summary`` (the vehicle's flight report), ``phases`` (sample phases seen in STATUSTEXT),
    ``texts``, ``wall_s``, ``sim_s``, ``report`` (paths). ``params`` are set by PARAM_SET before the
    flight; ``on_text(client, text)`` is called for each STATUSTEXT (tests inject faults there).
    ``fence``: fence items (:meth:`mission.geofence.GeoFence.items`) uploaded before the mission.
    ``timeout``: wall s for the flight. The vehicle keeps no state between calls (a fresh state
    directory each time); its output is copied to ``out_dir/vehicle.log``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("flight-*.json"):
        old.unlink()
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    t0 = time.monotonic()
    phases: list[str] = []
    texts: list[str] = []
    t_flight0 = t_flight1 = None
    report = None
    with tempfile.TemporaryDirectory(prefix="slung-sitl-demo-") as state:
        vehicle = SitlVehicle(state, controller=controller, speedup=speedup, seed=seed, config=config,
                              params=params, report_dir=out_dir)
        try:
            vehicle.start()
            client = vehicle.mavlink()

            def text_seen(severity, text):
                texts.append(text)
                t = client.sim_time or 0.0
                say(f"  [{t:7.1f} s] {text}")
                if text.startswith("SAMPLE") and ":" in text:
                    ph = text.split(":")[1].strip().split(" ")[0].rstrip(",")
                    if ph and (not phases or phases[-1] != ph):
                        phases.append(ph)
                if on_text is not None:
                    on_text(client, text)
            client.on_text = text_seen
            items = items if items is not None else builtin_mission_items()
            if fence:
                client.upload_mission(fence, mission_type=mavlink.MAV_MISSION_TYPE_FENCE)
                say(f"fence uploaded: {len(fence)} items")
            client.upload_mission(items)
            say(f"mission uploaded: {len(items) - 1} items")
            client.start_mission()
            t_flight0 = time.monotonic()
            say("armed, mission started")
            last = [""]

            def flight_over(m):
                line = f"mode {client.mode} armed={client.armed}"
                if line != last[0] and not quiet:
                    print(f"phase: {line} (t = {client.sim_time or 0.0:.1f} s)", flush=True)
                last[0] = line
                return client.armed is False
            client.wait_for("the end of the flight (the vehicle disarmed)", {"HEARTBEAT"}, flight_over,
                            timeout=FLIGHT_LIMIT_SIM_S, wall_limit=timeout)
            t_flight1 = time.monotonic()
            report = vehicle.report()
            sim_s = client.sim_time or 0.0
        finally:
            vehicle.stop()
            if vehicle.log_path.exists():
                shutil.copyfile(vehicle.log_path, out_dir / "vehicle.log")
    wall = time.monotonic() - t0
    summary = report or {}
    samples = summary.get("samples", [])
    ok = bool(report) and summary.get("landed") and summary.get("disarmed") and \
        summary.get("final_distance_from_home_m", 99.0) <= 1.0 and any(s["volume_ml"] > 0 for s in samples)
    if report:
        sim_s = max(sim_s, summary.get("phases", [{}])[-1].get("start_s", 0.0))
    stem = out_dir / "flight-1"
    flight_wall = (t_flight1 - t_flight0) if (t_flight0 is not None and t_flight1 is not None) else None
    return {"ok": bool(ok), "summary": summary, "phases": phases, "texts": texts, "wall_s": wall,
            "sim_s": sim_s, "flight_wall_s": flight_wall, "flight_sim_s": summary.get("duration_s"),
            "report": {k: str(stem.with_suffix("." + k)) for k in ("json", "md", "png")}}


def run(args) -> int:
    try:
        res = fly_mission(None, args.controller, args.speedup, args.seed, args.config, args.out, args.timeout,
                          args.quiet)
    except VehicleStartError as e:
        if e.status == 2:   # the vehicle refused the configuration: its one line, as `slung-sitl run` says it
            print(f"slung-sitl demo: {e.line.removeprefix('slung-sitl run: ')}", file=sys.stderr)
            return 2
        print(f"demo FAILED: {e}")
        return 1
    except (SitlError, RuntimeError) as e:
        print(f"demo FAILED: {e}")
        return 1

    s = res["summary"]
    print()
    print(markdown(s, "Demo flight report") if s else "no flight report")
    if s:
        print(f"report: {res['report']['md']}, {res['report']['json']}, {res['report']['png']}")
    fw, fs = res["flight_wall_s"], res["flight_sim_s"]
    if fw and fs:
        print(f"mission: {fs:.1f} s simulated in {fw:.1f} s wall ({fs / fw:.0f}x real time)")
    print(f"demo {'OK' if res['ok'] else 'FAILED'}: {res['wall_s']:.1f} s wall in all (start-up included)")
    return 0 if res["ok"] else 1
