"""What one real-time wake costs, cold against warm (docs/history/performance.md, "The third pass: the cost of a wake"):

    python -m slung_sitl.bench.wake [--ground] [--wakes 100] [--runs 3]

The work of one wake of a real-time vehicle at the default stream rates (0.1 s of sim time: five
navigation periods, then a core poll and its frames sent in one datagram to a UDP sink), measured in
thread CPU time three ways: back to back (warm caches), after a 10 ms sleep and after a 100 ms sleep
(the real-time loop's sleep between the streams' 0.1 s slots). Also the CPU time of the sleep itself.
Hovering at 5 m in GUIDED (``--ground``: landed, disarmed). Medians of ``--wakes`` wakes, per run.
"""
from __future__ import annotations

import argparse
import selectors
import socket
import statistics
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.sitl import build_vehicle
from gcs_bridge.core import MavlinkCore
from slung_sitl.bench.fleet import hover


def _vehicle(ground: bool):
    v = build_vehicle(controller="adrc")
    core = MavlinkCore(v, sysid=1, origin=v.origin, wall_time=time.time())
    v.advance(1.0)
    if ground:
        v.advance(10.0)
    else:
        hover(v)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    core.receive(gcs.heartbeat_encode(6, 8, 0, 0, 0).pack(gcs), ("udp", 0, ("127.0.0.1", 14550)), time.time(),
                 v.time_s)
    return v, core


def measure(ground: bool = False, wakes: int = 100, runs: int = 3) -> dict:
    """Median thread-CPU microseconds per wake: ``warm``, ``after_10ms``, ``after_100ms`` (lists, one
    per run), ``sleep_100ms`` (the CPU time of the sleep itself: one selector wait of 0.1 s)."""
    v, core = _vehicle(ground)
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setblocking(False)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    addr = sink.getsockname()
    sel = selectors.DefaultSelector()
    sel.register(sink, selectors.EVENT_READ)
    wall = [time.time()]

    def wake() -> float:
        c0 = time.thread_time()
        v.advance(0.1)
        wall[0] += 0.1
        out = core.poll(wall[0], v.time_s)
        if out:
            tx.sendto(b"".join(f for _, f in out), addr)
        return time.thread_time() - c0

    def drain() -> None:
        try:
            while True:
                sink.recv(65535)
        except BlockingIOError:
            pass

    res: dict = {"warm": [], "after_10ms": [], "after_100ms": [], "sleep_100ms": []}
    sel.select(0.0)
    for _ in range(runs):
        for key, pause in (("warm", 0.0), ("after_10ms", 0.01), ("after_100ms", 0.1)):
            cpu = []
            for _ in range(wakes):
                if pause:
                    time.sleep(pause)
                cpu.append(wake())
                drain()
            res[key].append(round(1e6 * statistics.median(cpu)))
        sl = []
        for _ in range(max(10, wakes // 4)):
            c0 = time.thread_time()
            sel.select(0.1)
            sl.append(time.thread_time() - c0)
        res["sleep_100ms"].append(round(1e6 * statistics.median(sl)))
    sel.close()
    sink.close()
    tx.close()
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m slung_sitl.bench.wake", description=__doc__.split("\n")[0])
    ap.add_argument("--ground", action="store_true", help="landed and disarmed instead of hovering")
    ap.add_argument("--wakes", type=int, default=100)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args(argv)
    r = measure(ground=a.ground, wakes=max(5, a.wakes), runs=max(1, a.runs))
    for k, vals in r.items():
        print(f"{k:12s} us per wake (thread CPU): median {statistics.median(vals):6.0f}   runs {vals}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
