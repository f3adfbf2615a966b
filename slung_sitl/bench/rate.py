"""The physics rate's effect on a flight (docs/physics.md, "The emulator's 2 ms step"):

    python -m slung_sitl.bench.rate [adrc|pid ...] [--rates 1000 500]

flies the built-in sampling mission on the embedded config at each ``sim.physics_hz`` (same seed, same
controller) and prints the flight report's figures side by side, the plant's event registers, and the
largest difference of the quad's and the canister's tracks (sampled every 0.1 s of sim time) from the
first rate's. Sim time only; the CPU figure is this process's.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from autopilot import config as cfgmod
from autopilot.modes import Mode
from autopilot.sitl import build_vehicle
from mission.builtin import builtin_mission_items


def fly(physics_hz: int, controller: str, limit_s: float = 400.0) -> tuple[dict, np.ndarray]:
    """The built-in mission at ``physics_hz``: (figures, track rows t, quad xyz, canister xyz)."""
    v = build_vehicle(config=cfgmod.load(overrides={"sim": {"physics_hz": int(physics_hz)}}), controller=controller)
    v.advance(1.5)
    if not (v.set_mission(builtin_mission_items()).ok and v.set_mode(Mode.GUIDED).ok and v.arm().ok
            and v.mission_start().ok):
        raise RuntimeError("the built-in mission did not start")
    c0, t0 = time.process_time(), v.time_s
    track = []
    while v.armed and v.time_s < limit_s:
        v.advance(0.1)
        track.append((v.time_s, *v.loop.state.pos.tolist(), *v.truth.load_pos.tolist()))
    cpu = time.process_time() - c0
    s = v.recorder.summary(v.home)
    ev = v.loop.plant.events()
    return ({"duration_s": v.time_s - t0, "sim_s_per_cpu_s": (v.time_s - t0) / cpu,
             "sample_ml": s["sample_volume_ml"], "max_swing_transit_deg": s["max_swing_transit_deg"],
             "max_tension_n": s["max_tension_n"], "home_distance_m": s["final_distance_from_home_m"],
             "energy_wh": s["energy_wh"], "charge_mah": s["charge_mah"], "snatches": ev.snatches,
             "snatch_peak_n": ev.snatch_peak_tension, "touchdowns": ev.touchdowns,
             "touchdown_speed_mps": ev.touchdown_speed}, np.array(track))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("controllers", nargs="*", default=["adrc", "pid"])
    ap.add_argument("--rates", type=int, nargs="+", default=[1000, 500])
    a = ap.parse_args(argv)
    for ctrl in a.controllers:
        runs = [fly(hz, ctrl) for hz in a.rates]
        print(f"{ctrl}: " + "  ".join(f"{hz} Hz" for hz in a.rates))
        for k in runs[0][0]:
            print(f"  {k:24s}" + "".join(f"{r[0][k]:14.4f}" for r in runs))
        ref = runs[0][1]
        for hz, (_, tr) in zip(a.rates[1:], runs[1:]):
            n = min(len(ref), len(tr))
            dq = float(np.abs(ref[:n, 1:4] - tr[:n, 1:4]).max())
            dl = float(np.abs(ref[:n, 4:7] - tr[:n, 4:7]).max())
            print(f"  track vs {a.rates[0]} Hz at {hz} Hz: quad {dq * 1000:.2f} mm, canister {dl * 1000:.2f} mm "
                  f"(largest, {n} samples)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
