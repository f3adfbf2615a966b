"""Speed of the whole stack (``slung-sitl bench --only stack``; docs/performance.md).

``bench_stack``: the emulated vehicle (physics 1 kHz, control 500 Hz, navigation 50 Hz) behind the
MAVLink bridge in :class:`gcs_bridge.runner.Runner` at ``--speedup max``, streaming its telemetry to
one UDP peer (a socket in its own process that reads and discards), flying a fixed GUIDED pattern:
arm, take off to 5 m, a square of 10 m legs, land, again and again for >= 10 s of wall time (a run).
``stack_rtf`` = simulated seconds / wall seconds of those flights, ``stack_rtf_cpu`` = per CPU second
of this process; each the median of 3 runs with ``_min`` / ``_max`` (boot to armable, which loads the
numba caches, is not timed).

``armable_wall_s``: wall time from the start of ``build_vehicle`` (imports and numba cache loads
included, in a fresh interpreter) until the vehicle reports ready to arm, at speed-up 1.
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time

from autopilot.interface import PositionTarget
from autopilot.modes import Mode
from autopilot.flight import Phase
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.run import attach_onboard_log, detach_onboard_log

LEG_M = 10.0
ALT_M = 5.0


class _Sink:
    """A UDP peer that reads and discards, in its own process (as a real GCS would be: it must not
    take the vehicle's interpreter lock)."""

    _CODE = ("import socket,sys\n"
             "s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM);s.bind(('127.0.0.1',0))\n"
             "print(s.getsockname()[1],flush=True)\n"
             "s.settimeout(120.0)\n"
             "n=0\n"
             "while True:\n"
             "    try:\n"
             "        s.recv(65536);n+=1\n"
             "    except socket.timeout:\n"
             "        break\n")

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", self._CODE], stdout=subprocess.PIPE, text=True)
        self.port = int(self.proc.stdout.readline())
        self.packets = -1   # counted in the other process (not reported back)

    def close(self):
        self.proc.kill()
        self.proc.wait(5)


def fly_pattern(runner, vehicle, legs: int = 4, leg_timeout: float = 20.0) -> None:
    """GUIDED, arm, take off to ALT_M, ``legs`` legs of a LEG_M square, land; sim time only."""
    v = vehicle

    def run_until(pred, sim_timeout):
        end = v.time_s + sim_timeout
        runner.run_until(lambda: pred() or v.time_s >= end)
        return pred()

    home = v.home
    assert v.set_mode(Mode.GUIDED).ok
    r = v.arm()
    assert r.ok, r
    assert v.takeoff(ALT_M).ok
    z = home[2] + ALT_M
    run_until(lambda: v.flight.phase == Phase.HOLD, 20.0)
    corners = [(LEG_M, 0.0), (LEG_M, LEG_M), (0.0, LEG_M), (0.0, 0.0)]
    for k in range(legs):
        x, y = corners[k % 4]
        goal = (home[0] + x, home[1] + y, z)
        r = v.set_position_target(PositionTarget(pos_enu=goal))
        assert r.ok, (r, v.mode, v.flight.phase, round(v.time_s, 2))
        run_until(lambda: v.shaper.at_goal(0.05) and _dist(v.loop.estimate.pos, goal) < 0.3, leg_timeout)
        run_until(lambda: False, 1.0)          # settle
    assert v.land().ok
    run_until(lambda: not v.armed, 30.0)


def _dist(p, q) -> float:
    return sum((float(a) - float(b)) ** 2 for a, b in zip(p, q)) ** 0.5


def stack_run(min_wall_s: float = 10.0, controller: str = "adrc", legs: int = 4, port: int = 0,
              logs: bool = True) -> dict:
    """One run: the pattern flown again and again (arm, take off, square, land) until ``min_wall_s`` of
    wall time have passed; sim s per wall s and per CPU s of the flights. A vehicle whose battery can
    no longer arm or has used half its battery (a run is ~1,000 s of flight) is replaced by a fresh one, untimed.
    ``logs``: with its onboard log (as ``slung-sitl run``; in a temporary directory)."""
    sim = wall = cpu = 0.0
    flights = 0
    v = runner = sink = None
    tmp = tempfile.TemporaryDirectory(prefix="slung-sitl-bench-") if logs else None

    def fresh():
        nonlocal v, runner, sink
        if runner is not None:
            runner.close()
        if sink is not None:
            detach_onboard_log(v, sink)
        v = build_vehicle(controller=controller)
        sink = attach_onboard_log(v, f"{tmp.name}/logs") if logs else None
        runner = Runner(v, speedup="max", outs=[("127.0.0.1", port)])
        runner.run_until(lambda: v.prearm_ok() or v.time_s > 10.0)   # boot (+ numba cache loads)

    try:
        fresh()
        while wall < min_wall_s or flights == 0:
            # (a landing that outlasted the pattern's bound finishes first; untimed)
            runner.run_until(lambda: not v.armed, timeout_wall=30.0)
            v.set_mode(Mode.GUIDED)
            t_ready = v.time_s + 5.0
            if not runner.run_until(lambda: v.prearm_ok() or v.time_s > t_ready, timeout_wall=30.0) \
                    or not v.prearm_ok() or v.loop.outputs().battery_soc < 0.5:
                fresh()          # (and before its battery could run low in the middle of a pattern)
            sim0, w0, c0 = v.time_s, time.perf_counter(), time.process_time()
            fly_pattern(runner, v, legs=legs)
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
            sim += v.time_s - sim0
            flights += 1
        landed = bool(not v.armed and v.landed)
    finally:
        if runner is not None:
            runner.close()
        if sink is not None:
            detach_onboard_log(v, sink)
        if tmp is not None:
            tmp.cleanup()
    return {"rtf": sim / wall, "rtf_cpu": sim / cpu, "sim_s": sim, "wall_s": wall, "flights": flights,
            "landed": landed}


def bench_stack(quick: bool = False, controller: str = "adrc", armable: bool = True, logs: bool = True) -> dict:
    """``stack_rtf`` / ``stack_rtf_cpu``: the median of 3 runs of >= 10 s of wall time each (quick: one
    run of one 2-leg pattern), with ``_min`` / ``_max``; ``logs``: the vehicle keeps its onboard log."""
    sink = _Sink()
    try:
        runs = ([stack_run(0.0, controller, legs=2, port=sink.port, logs=logs)] if quick else
                [stack_run(10.0, controller, port=sink.port, logs=logs) for _ in range(3)])
    finally:
        sink.close()
    res = {}
    for key in ("rtf", "rtf_cpu"):
        vals = [r[key] for r in runs]
        res[f"stack_{key}"] = round(statistics.median(vals), 1)
        res[f"stack_{key}_min"] = round(min(vals), 1)
        res[f"stack_{key}_max"] = round(max(vals), 1)
    res.update({"stack_sim_s": round(sum(r["sim_s"] for r in runs), 1),
                "stack_wall_s": round(sum(r["wall_s"] for r in runs), 2),
                "stack_runs": len(runs), "stack_flights": sum(r["flights"] for r in runs),
                "stack_landed": all(r["landed"] for r in runs)})
    if armable:
        res["armable_wall_s"] = bench_armable()
    return res


_ARMABLE = r"""
import time
t0 = time.perf_counter()
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
import socket
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
v = build_vehicle()
r = Runner(v, speedup=1.0, outs=[("127.0.0.1", s.getsockname()[1])])
r.run_until(lambda: v.prearm_ok(), timeout_wall=30.0)
print(time.perf_counter() - t0)
r.close()
"""


def bench_armable() -> float:
    """Seconds of wall time from a fresh interpreter's ``import autopilot.sitl`` to armable (speed-up 1)."""
    out = subprocess.run([sys.executable, "-c", _ARMABLE], capture_output=True, text=True, timeout=120)
    try:
        return round(float(out.stdout.strip().splitlines()[-1]), 2)
    except (ValueError, IndexError):
        raise RuntimeError(f"armable benchmark failed: {out.stderr[-500:]}")
