"""``slung-sitl demo``: the vehicle (``slung-sitl run`` in its own process) and a built-in pymavlink
ground client, talking over real UDP.

The client uploads the built-in sampling mission, switches to GUIDED, arms, starts the mission with
MAV_CMD_MISSION_START (as QGC and MAVProxy do with ArduCopter), prints a live phase line, and reads
back the flight report the vehicle writes when it disarms. Exit status 0 only if a sample came home
and the vehicle landed and disarmed within 1 m of home.
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from autopilot.config import load as load_config
from autopilot.control import table
from mission.builtin import builtin_mission_items
from slung_sitl.groundclient import GroundClient, GroundClientError, mavlink
from slung_sitl.report import markdown


def configure(p) -> None:
    p.add_argument("--controller", choices=table.names(), default="adrc")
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


def start_vehicle(port: int, controller="adrc", speedup="max", seed=0, config=None, report_dir=None,
                  state_dir=None, extra=(), log_path=None) -> subprocess.Popen:
    """``slung-sitl run`` in a child process, sending to udp:127.0.0.1:``port``."""
    cmd = [sys.executable, "-m", "slung_sitl.cli", "run", "--speedup", str(speedup), "--out",
           f"udp:127.0.0.1:{port}", "--controller", controller, "--seed", str(seed)]
    if config:
        cmd += ["--config", str(config)]
    if report_dir:
        cmd += ["--report-dir", str(report_dir)]
    if state_dir:
        cmd += ["--state-dir", str(state_dir)]
    cmd += list(extra)
    out = open(log_path, "w") if log_path else subprocess.DEVNULL
    return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def stop_vehicle(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def fly_mission(items=None, controller="adrc", speedup="max", seed=0, config=None, out_dir="demo-report",
                timeout=600.0, quiet=False, params=None, on_text=None) -> dict:
    """Fly ``items`` (default: the built-in sampling mission) through a real UDP link. Returns
    ``ok``, ``summary`` (the vehicle's flight report), ``phases`` (sample phases seen in STATUSTEXT),
    ``texts``, ``wall_s``, ``sim_s``, ``report`` (paths). ``params`` are set by PARAM_SET before the
    flight; ``on_text(client, text)`` is called for each STATUSTEXT (tests inject faults there)."""

    load_config(config)  # a broken configuration is reported here, before any process starts
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("flight-*.json"):
        old.unlink()
    port = free_udp_port()
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    t0 = time.monotonic()
    proc = start_vehicle(port, controller, speedup, seed, config, report_dir=out_dir,
                         log_path=out_dir / "vehicle.log")
    client = GroundClient(f"udpin:127.0.0.1:{port}")
    phases: list[str] = []
    texts: list[str] = []
    sim_s = 0.0
    t_flight0 = t_flight1 = None
    try:
        t_hb = time.monotonic()
        while True:
            try:
                client.wait_heartbeat(timeout=1.0)
                break
            except GroundClientError:
                if proc.poll() is not None or time.monotonic() - t_hb > 60:
                    log = (out_dir / "vehicle.log").read_text(errors="replace").strip().splitlines()
                    raise GroundClientError("the vehicle never answered"
                                            + (f": {log[-1]}" if log else "")) from None
        client.start_heartbeat()
        for name, value in (params or {}).items():
            client.set_param(name, value)
        items = items if items is not None else builtin_mission_items()
        ack = client.upload_mission(items)
        if ack != mavlink.MAV_MISSION_ACCEPTED:
            raise RuntimeError(f"mission upload refused (MAV_MISSION_RESULT {ack}): "
                               f"{client.texts[-1][2] if client.texts else ''}")
        say(f"mission uploaded: {len(items) - 1} items")
        client.wait_armable(timeout=60)
        client.set_mode("GUIDED")
        client.arm()
        if client.command(mavlink.MAV_CMD_MISSION_START, 0, 0) != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError("MISSION_START refused")
        t_flight0 = time.monotonic()
        say("armed, mission started")
        deadline = time.monotonic() + timeout
        last = ""
        report = None
        t_flight1 = None
        while time.monotonic() < deadline:
            m = client.recv({"HEARTBEAT", "STATUSTEXT", "SYSTEM_TIME"}, 1.0)
            if m is None:
                pass
            elif m.get_type() == "SYSTEM_TIME":
                sim_s = m.time_boot_ms / 1000.0
            elif m.get_type() == "STATUSTEXT":
                text = m.text
                texts.append(text)
                say(f"  [{sim_s:7.1f} s] {text}")
                if text.startswith("SAMPLE") and ":" in text:
                    ph = text.split(":")[1].strip().split(" ")[0].rstrip(",")
                    if ph and (not phases or phases[-1] != ph):
                        phases.append(ph)
                if on_text is not None:
                    on_text(client, text)
            elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                line = f"mode {m.custom_mode} armed={armed}"
                if line != last and not quiet:
                    print(f"phase: {line} (t = {sim_s:.1f} s)", flush=True)
                last = line
                if not armed:
                    t_flight1 = time.monotonic() if t_flight1 is None else t_flight1
                    files = sorted(out_dir.glob("flight-*.json"))
                    if files:
                        report = json.loads(files[-1].read_text())
                        break
        summary = report or {}
        samples = summary.get("samples", [])
        ok = bool(report) and summary.get("landed") and summary.get("disarmed") and \
            summary.get("final_distance_from_home_m", 99.0) <= 1.0 and \
            any(s["volume_ml"] > 0 for s in samples)
        if report:
            sim_s = max(sim_s, summary.get("phases", [{}])[-1].get("start_s", 0.0))
    finally:
        wall = time.monotonic() - t0
        client.close()
        stop_vehicle(proc)
    stem = out_dir / "flight-1"
    flight_wall = (t_flight1 - t_flight0) if (t_flight0 is not None and t_flight1 is not None) else None
    return {"ok": bool(ok), "summary": summary, "phases": phases, "texts": texts, "wall_s": wall,
            "sim_s": sim_s, "flight_wall_s": flight_wall, "flight_sim_s": summary.get("duration_s"),
            "report": {k: str(stem.with_suffix("." + k)) for k in ("json", "md", "png")}}


def run(args) -> int:
    try:
        res = fly_mission(None, args.controller, args.speedup, args.seed, args.config, args.out, args.timeout,
                          args.quiet)
    except (GroundClientError, RuntimeError) as e:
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
