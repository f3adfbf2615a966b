"""Cost of real time (``slung-sitl bench --only realtime``; docs/performance.md).

The vehicle (``build_vehicle()``, PD-ADRC) behind :class:`gcs_bridge.runner.Runner` at speed-up 1 in
this process, streaming at its default rates to one pymavlink ground station in its own process
(:mod:`slung_sitl.bench.gcs`: it beats at 1 Hz and parses everything). The figures are this
process's **CPU time** (``time.process_time``: every thread of the process, user + system) per wall
second, in percent of one core:

* ``realtime_cpu_pct_ground``: landed, disarmed, the GCS connected;
* ``realtime_cpu_pct``: hovering at 5 m in GUIDED after the GCS's take-off.

Each is the median of ``runs`` consecutive windows of ``seconds`` wall seconds (``_min``/``_max``
beside it); ``realtime_sim_wall`` is the lowest sim/wall ratio of the hover windows.

``slung-sitl bench --only realtime_fence``: the geofence's cost in the same hover, 10 polygons of 20
vertices uploaded (:func:`fence_items`): hover windows with the fence on (FENCE_ENABLE 1) and off
alternate, ``realtime_fence_delta_pct`` is the median of the paired differences (on - off), so that
what the machine's other load does to one window it does to its pair.
"""
from __future__ import annotations

import math
import queue
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from autopilot.flight import Phase
from autopilot.sitl import build_vehicle
from gcs_bridge.runner import Runner
from slung_sitl.run import attach_onboard_log, detach_onboard_log
from slung_sitl.testing import free_port


class GcsProcess:
    """:mod:`slung_sitl.bench.gcs` in a child process; its output lines arrive in :attr:`lines`."""

    def __init__(self, port: int):
        self.proc = subprocess.Popen([sys.executable, "-m", "slung_sitl.bench.gcs", "--port", str(port)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.strip())

    def saw(self, word: str) -> bool:
        """True once the GCS has printed a line starting with ``word`` (or an ``error`` line)."""
        while True:
            try:
                self.seen.append(self.lines.get_nowait())
            except queue.Empty:
                break
        return any(s.startswith(word) or s.startswith("error") for s in self.seen)

    def send(self, line: str) -> None:
        self.seen.clear()
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        try:
            self.send("quit")
            self.proc.wait(5)
        except (OSError, ValueError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait(5)


def _window(runner, v, seconds: float) -> tuple[float, float]:
    """(CPU % of one core, sim/wall) over ``seconds`` wall seconds of the runner."""
    c0, w0, s0 = time.process_time(), time.monotonic(), v.time_s
    runner.run_until(timeout_wall=seconds)
    wall = time.monotonic() - w0
    return 100.0 * (time.process_time() - c0) / wall, (v.time_s - s0) / wall


def _hovering(controller: str, logs: bool = True):
    """The vehicle behind its runner, the GCS connected and settled: (vehicle, runner, gcs, close).
    ``logs``: the vehicle keeps its onboard log (as ``slung-sitl run``; in a temporary directory);
    ``close()`` stops the GCS and the runner and drops the log."""
    port = free_port()
    v = build_vehicle(controller=controller)
    tmp = tempfile.TemporaryDirectory(prefix="slung-sitl-bench-") if logs else None
    sink = attach_onboard_log(v, f"{tmp.name}/logs") if logs else None
    runner = Runner(v, speedup=1.0, outs=[("127.0.0.1", port)])
    gcs = GcsProcess(port)

    def close() -> None:
        gcs.close()
        runner.close()
        if sink is not None:
            detach_onboard_log(v, sink)
            tmp.cleanup()
    if not runner.run_until(lambda: gcs.saw("ready"), timeout_wall=60.0) or gcs.saw("error"):
        close()
        raise RuntimeError(f"the GCS did not connect: {gcs.seen}")
    runner.run_until(timeout_wall=2.0)                           # the GCS's first requests settle
    return v, runner, gcs, close


def _take_off(v, runner, gcs) -> None:
    gcs.send("fly 5")
    if not runner.run_until(lambda: gcs.saw("ok"), timeout_wall=60.0) or gcs.saw("error"):
        raise RuntimeError(f"the GCS could not take off: {gcs.seen}")
    runner.run_until(lambda: v.flight.phase == Phase.HOLD and not v.landed, timeout_wall=60.0)
    runner.run_until(timeout_wall=3.0)                           # settle in the hover


def measure(seconds: float = 20.0, runs: int = 3, ground_s: float = 10.0, ground_runs: int = 3,
            controller: str = "adrc", logs: bool = True) -> dict:
    """The figures of the module doc; raises RuntimeError if the GCS could not fly the vehicle.
    ``logs``: the vehicle keeps its onboard log (as ``slung-sitl run``; in a temporary directory)."""
    v, runner, gcs, close = _hovering(controller, logs)
    try:
        ground = [_window(runner, v, ground_s)[0] for _ in range(ground_runs)]
        _take_off(v, runner, gcs)
        hover = [_window(runner, v, seconds) for _ in range(runs)]
        hovering = v.armed and not v.landed and v.flight.phase == Phase.HOLD
    finally:
        close()
    cpu = [h[0] for h in hover]
    return {"realtime_cpu_pct": round(statistics.median(cpu), 2), "realtime_cpu_pct_min": round(min(cpu), 2),
            "realtime_cpu_pct_max": round(max(cpu), 2),
            "realtime_cpu_pct_ground": round(statistics.median(ground), 2),
            "realtime_cpu_pct_ground_min": round(min(ground), 2),
            "realtime_cpu_pct_ground_max": round(max(ground), 2),
            "realtime_sim_wall": round(min(h[1] for h in hover), 4), "realtime_hovering": bool(hovering),
            "realtime_lag_warnings": runner.lag_warnings}


def fence_items(v, polygons: int = 10, vertices: int = 20) -> list:
    """A fence of ``polygons`` polygons of ``vertices`` vertices around ``v``'s home: an inclusion ring of
    300 m radius and exclusion rings of 10 m radius 60 m out (none near the hover over home)."""
    from mission.geofence import GeoFence, Zone, numbered
    o = v.origin

    def ring(ce, cn, r, inclusion):
        return Zone(inclusion, tuple(o.to_geodetic(ce + r * math.cos(2 * math.pi * k / vertices),
                                                   cn + r * math.sin(2 * math.pi * k / vertices), 0.0)[:2]
                                     for k in range(vertices)))
    zones = [ring(0.0, 0.0, 300.0, True)] + [
        ring(60.0 * math.cos(2 * math.pi * k / (polygons - 1)), 60.0 * math.sin(2 * math.pi * k / (polygons - 1)),
             10.0, False) for k in range(polygons - 1)]
    return GeoFence(numbered(zones)).items()


def measure_fence(seconds: float = 20.0, pairs: int = 3, controller: str = "adrc") -> dict:
    """The hover's CPU with the fence of :func:`fence_items` on and off, in alternating windows."""
    v, runner, gcs, close = _hovering(controller)
    try:
        r = v.set_fence(fence_items(v))
        if not r.ok:
            raise RuntimeError(f"the fence was refused: {r.reason}")
        _take_off(v, runner, gcs)
        on, off = [], []
        for _ in range(pairs):
            for enable, out in ((0, off), (1, on)):
                v.params.set("FENCE_ENABLE", enable, persist=False)
                runner.run_until(timeout_wall=1.0)
                out.append(_window(runner, v, seconds)[0])
        checked = v.fence.active & 4 and v.fence.zones is not None and v.fence.zones.count == 10
    finally:
        close()
    return {"realtime_fence_on_cpu_pct": round(statistics.median(on), 2),
            "realtime_fence_off_cpu_pct": round(statistics.median(off), 2),
            "realtime_fence_delta_pct": round(statistics.median(a - b for a, b in zip(on, off)), 2),
            "realtime_fence_deltas": [round(a - b, 2) for a, b in zip(on, off)],
            "realtime_fence_zones_checked": bool(checked)}


def bench_realtime(quick: bool = False) -> dict:
    """``slung-sitl bench --only realtime``: 3 hover windows of 20 s (quick: 1 of 10 s)."""
    if quick:
        return measure(seconds=10.0, runs=1, ground_s=5.0, ground_runs=1)
    return measure()


def bench_realtime_fence(quick: bool = False) -> dict:
    """``slung-sitl bench --only realtime_fence``: 3 pairs of 20 s hover windows (quick: 1 pair of 10 s)."""
    return measure_fence(seconds=10.0, pairs=1) if quick else measure_fence()
