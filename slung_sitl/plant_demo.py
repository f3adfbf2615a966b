"""``slung-sitl plant-demo``: the bare plant, open loop. Hover trim, then the canister displaced sideways
and released; prints a few lines of state (no controller: the quad is free and only the trim
voltages are applied, so the swing also rocks and drifts it a little)."""
from __future__ import annotations

import argparse
import math

import numpy as np

from physics import Plant, PlantParams


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--swing-deg", type=float, default=10.0, help="initial cable angle (default 10)")
    parser.add_argument("--duration", type=float, default=3.0, help="seconds of swing (default 3)")
    parser.add_argument("--every", type=float, default=0.25, help="print interval, s (default 0.25)")
    parser.add_argument("--altitude", type=float, default=2.0, help="hover altitude, m (default 2)")
    parser.add_argument("--environment", default="calm", choices=("calm", "thesis"),
                        help="calm air or the thesis' wind (default calm)")


def run(args: argparse.Namespace) -> int:
    plant = Plant(PlantParams.from_seed(), environment=args.environment, rng=np.random.default_rng(0))
    p = plant.params
    state, volts = plant.trim_hover(pos=(0.0, 0.0, args.altitude))
    om = state.rotor_speeds[0]
    print(f"hover trim: Omega_H = {om:.2f} rad/s, V = {volts[0]:.3f} V per motor, "
          f"thrust {plant.outputs(state, volts).thrust:.3f} N = (M + m) g")
    th = math.radians(args.swing_deg)
    att = state.pos + np.array([0.0, 0.0, -p.cable_r_pen])
    state = state.replace(load_pos=att + p.cable_length * np.array([math.sin(th), 0.0, -math.cos(th)]))
    print(f"load displaced {args.swing_deg:g} deg in +x and released; fixed-pivot period "
          f"{2 * math.pi * math.sqrt(p.cable_length / p.vehicle_gravity):.3f} s")
    print(f"{'t s':>6} {'x m':>8} {'y m':>8} {'z m':>8} {'theta deg':>9} {'cable deg':>9} "
          f"{'tension N':>9} {'batt V':>7}")
    n_every = max(1, int(round(args.every / plant.dt)))
    n_total = int(round(args.duration / plant.dt))
    done = 0
    while True:
        o = plant.outputs(state, volts)
        print(f"{o.t:6.2f} {o.pos[0]:8.4f} {o.pos[1]:8.4f} {o.pos[2]:8.4f} {math.degrees(o.euler[1]):9.3f} "
              f"{math.degrees(o.cable_angle):9.3f} {o.tension:9.4f} {o.battery_voltage:7.3f}")
        if done >= n_total:
            break
        n = min(n_every, n_total - done)
        state = plant.steps(state, volts, n)
        done += n
    return 0
