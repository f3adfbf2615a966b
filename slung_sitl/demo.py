"""``slung-sitl demo``: the vehicle and a built-in pymavlink ground client over real UDP.

The client uploads the built-in sampling mission, switches to GUIDED, arms, starts the mission with
MAV_CMD_MISSION_START (as QGC and MAVProxy do with ArduCopter), prints a live phase line and a final
report. Exit status 0 only if a sample came home and the vehicle landed and disarmed within 1 m of
home.
"""
from __future__ import annotations

import math
import socket
import sys
import time
from pathlib import Path


def configure(p) -> None:
    p.add_argument("--controller", choices=("adrc", "pid"), default="adrc")
    p.add_argument("--speedup", default="max", metavar="max|X", help="simulation speed (default max)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", metavar="FILE", default=None)
    p.add_argument("--out", metavar="DIR", default="demo-report", help="where the flight report goes")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit (s)")
    p.add_argument("--quiet", action="store_true")


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def fly_demo(controller="adrc", speedup="max", seed=0, config=None, out_dir="demo-report", timeout=600.0,
             quiet=False, items=None, on_event=None, setup=None) -> dict:
    """Run the demo; returns a result dict (``ok``, ``summary``, ``phases``, ``report`` paths, ``wall_s``,
    ``sim_s``). ``setup(vehicle, client)`` runs after connecting (tests use it to inject faults)."""
    from autopilot.sitl import build_vehicle
    from gcs_bridge.runner import Runner
    from mission.builtin import builtin_mission_items
    from slung_sitl.groundclient import GroundClient, mavlink
    from slung_sitl.report import write_report

    port = free_udp_port()
    vehicle = build_vehicle(config_path=config, controller=controller, seed=seed)
    reports: list[dict] = []

    def on_flight_end(v, rec, summary):
        water = [w.polygon for w in v.config.environment.water]
        surf = v.config.environment.water[0].surface_z if v.config.environment.water else None
        paths = write_report(rec, out_dir, summary, stem=f"flight-{len(reports) + 1}", water_polys=water,
                             water_surface=surf, title=f"slung-sitl demo ({summary.get('controller')})")
        reports.append({"summary": summary, "paths": {k: str(p) for k, p in paths.items()}})

    vehicle.flight_end_hooks.append(on_flight_end)
    runner = Runner(vehicle, speedup=speedup, outs=[("127.0.0.1", port)])
    client = GroundClient(f"udpin:127.0.0.1:{port}")
    phases: list[str] = []
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    t_wall0 = time.monotonic()
    runner.start()
    ok = False
    try:
        client.wait_heartbeat(timeout=20)
        client.start_heartbeat()
        if setup is not None:
            setup(vehicle, client)
        items = items if items is not None else builtin_mission_items()
        ack = client.upload_mission(items)
        if ack != mavlink.MAV_MISSION_ACCEPTED:
            raise RuntimeError(f"mission upload refused (MAV_MISSION_RESULT {ack})")
        say(f"mission uploaded: {len(items) - 1} items")
        client.wait_armable(timeout=30)
        client.set_mode("GUIDED")
        client.arm()
        res = client.command(mavlink.MAV_CMD_MISSION_START, 0, 0)
        if res != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError(f"MISSION_START refused (result {res})")
        say("armed, mission started")
        armed_seen = True
        deadline = time.monotonic() + timeout
        last_line = ""
        while time.monotonic() < deadline:
            m = client.recv({"HEARTBEAT", "STATUSTEXT", "NAMED_VALUE_FLOAT", "GLOBAL_POSITION_INT"}, 1.0)
            if m is None:
                continue
            t = m.get_type()
            if t == "STATUSTEXT":
                say(f"  [{vehicle.time_s:7.1f} s] {m.text}")
                if on_event:
                    on_event(vehicle, client, m.text)
            elif t == "HEARTBEAT" and m.get_srcComponent() == 1:
                armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                tel = vehicle.telemetry()
                line = f"{tel.mode.value}:{tel.sample_phase or vehicle.flight.phase}"
                if line != last_line:
                    phases.append(line)
                    last_line = line
                    if not quiet:
                        print(f"phase {line:24s} t={tel.time_s:7.1f} s alt={tel.pos_enu[2]:6.2f} m "
                              f"fill={tel.fill_ml:5.0f} mL swing={math.degrees(tel.swing_angle):5.1f} deg", flush=True)
                if armed_seen and not armed and reports:
                    break
        summary = reports[-1]["summary"] if reports else vehicle.flight_summary()
        samples = summary.get("samples", [])
        ok = bool(reports) and summary.get("landed") and summary.get("disarmed") and \
            summary.get("final_distance_from_home_m", 99) <= 1.0 and \
            any(s["volume_ml"] > 0 and s["outcome"] in ("filled", "timeout", "lift_limit") for s in samples)
    finally:
        wall = time.monotonic() - t_wall0
        runner.close()
        client.close()
    return {"ok": bool(ok), "summary": reports[-1]["summary"] if reports else {}, "phases": phases,
            "report": reports[-1]["paths"] if reports else {}, "wall_s": wall, "sim_s": vehicle.time_s,
            "vehicle": vehicle}


def run(args) -> int:
    res = fly_demo(args.controller, args.speedup, args.seed, args.config, args.out, args.timeout, args.quiet)
    s = res["summary"]
    from slung_sitl.report import markdown

    print()
    print(markdown(s, "Demo flight report") if s else "no flight report")
    if res["report"]:
        print(f"report: {res['report'].get('md')}, {res['report'].get('json')}, {res['report'].get('png')}")
    print(f"demo {'OK' if res['ok'] else 'FAILED'}: {res['sim_s']:.1f} s simulated in {res['wall_s']:.1f} s wall")
    return 0 if res["ok"] else 1


def bench_demo(quick: bool = False) -> dict:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        res = fly_demo(out_dir=d, quiet=True)
    return {"demo_wall_s": round(res["wall_s"], 2), "demo_rtf": round(res["sim_s"] / res["wall_s"], 1),
            "demo_ok": res["ok"]}
