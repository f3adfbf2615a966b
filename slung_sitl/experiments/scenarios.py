"""The experiment table: every scenario of chapter 4 (and the hold and sweeps beyond it), the groups
``--only`` selects by, and each scenario's set-point as a function of sim time.

World frame ENU, metres, radians, seconds of sim time (t = 0 is the start of the recorded part; a
scenario with ``warmup`` settles from t = -warmup). See the package docstring for what each scenario is.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

CONTROLLERS = ("PID", "ADRC")               # both fly every scenario, in this order
LABEL = {"PID": "PID", "ADRC": "PD-ADRC"}   # their names in tables, figures and claims
WARMUP = 5.0                # s of settling before t = 0 where a scenario starts from a non-trim state

SWEEP_X = (0.1, 0.25, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)     # m
SWEEP_PHI = (0.04, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1)        # rad
GROUPS = ("4.1", "4.1w", "4.2", "4.3", "4.4", "hold", "sweep-x", "sweep-phi")


@dataclass(frozen=True)
class Scenario:
    """One experiment, flown by each controller."""
    name: str
    group: str                  # 4.1, 4.1w, 4.2, 4.3, hold, sweep-x, sweep-phi
    kind: str                   # attitude | step | trajectory | hold
    duration: float             # s of recorded sim time (t >= 0)
    size: float = 0.0           # phi (rad) or X step (m)
    noise_ts: float = 0.0       # noise sample time (0: no noise)
    surface: float = -0.25      # pool surface z_w (m); the quad starts at Z = 0
    fill: str = "full"          # full | empty
    t_dist: float = 0.0         # disturbance onset (s) for the "after" metrics
    warmup: float = 0.0         # s of settling at t < 0
    max_tilt: float | None = None
    noisy: bool = False         # Monte Carlo over seeds applies
    noise_power: float = 0.005  # of the band-limited white noise (thesis: 0.005)
    xy_gain: float = 1.0        # x the position loops' P (and sqrt of it on D): 4.4's "too fast PIDx/PIDy"


def _scenarios() -> dict[str, Scenario]:
    S: list[Scenario] = []
    for phi in (0.04, 0.4):
        S.append(Scenario(f"4.1-phi{phi:g}", "4.1", "attitude", 25.0, size=phi, surface=-0.40, t_dist=10.0))
    for phi in (0.04, 0.4):
        S.append(Scenario(f"4.1w-phi{phi:g}", "4.1w", "attitude", 25.0, size=phi, surface=-0.25, t_dist=10.0,
                          warmup=WARMUP))
    for x in (0.1, 0.3, 0.4):
        S.append(Scenario(f"4.2-x{x:g}", "4.2", "step", 30.0, size=x, surface=-0.25, t_dist=12.0,
                          warmup=WARMUP))
    for ts in (0.1, 0.005):
        S.append(Scenario(f"4.3-ts{ts:g}", "4.3", "trajectory", 30.0, noise_ts=ts, surface=-0.75,
                          t_dist=10.0, noisy=True))
    S.append(Scenario("4.3-clean", "4.3", "trajectory", 30.0, surface=-0.75, t_dist=10.0))
    # the thesis' "increasing the noise power further favours the PD-ADRC": 100x the power at 0.005 s
    S.append(Scenario("4.3-loud", "4.3", "trajectory", 30.0, noise_ts=0.005, surface=-0.75, t_dist=10.0,
                      noisy=True, noise_power=0.5))
    # 4.4: "making PIDx/PIDy very fast ... can result in a faulty behaviour": 4.2's 0.4 m step with the
    # position loops 4x and 16x faster in P (D x2, x4: the same damping ratio)
    for k in (4.0, 16.0):
        S.append(Scenario(f"4.4-fastxy{k:g}", "4.4", "step", 30.0, size=0.4, surface=-0.25, t_dist=12.0,
                          warmup=WARMUP, xy_gain=k))
    S.append(Scenario("hold-full", "hold", "hold", 60.0, surface=-0.25, fill="full", warmup=WARMUP))
    S.append(Scenario("hold-empty", "hold", "hold", 60.0, surface=-0.25, fill="empty", warmup=WARMUP))
    for x in SWEEP_X:
        S.append(Scenario(f"sweep-x-{x:g}", "sweep-x", "step", 25.0, size=x, surface=-0.25, t_dist=12.0,
                          warmup=WARMUP))
    for phi in SWEEP_PHI:
        S.append(Scenario(f"sweep-phi-{phi:g}", "sweep-phi", "attitude", 20.0, size=phi, surface=-0.25,
                          t_dist=10.0, max_tilt=1.3, warmup=WARMUP))
    return {s.name: s for s in S}


SCENARIOS = _scenarios()    # name -> Scenario, in table order (the order of every output)


def select(only: list[str] | None) -> list[Scenario]:
    """Scenario names, group names (4.1, 4.2, 4.3, hold, sweep-x, sweep-phi), ``thesis``, ``sweep``
    or ``all``; a trailing ``*`` matches a prefix. An unknown token raises ``KeyError`` naming it and
    what is known."""
    if not only:
        return list(SCENARIOS.values())
    out: list[Scenario] = []
    for item in only:
        for tok in str(item).split(","):
            tok = tok.strip()
            if not tok:
                continue
            hit = _matching(tok)
            if not hit:
                raise KeyError(f"unknown scenario {tok!r} (groups: {', '.join(GROUPS)}, thesis, sweep, all; "
                               f"names: {', '.join(SCENARIOS)})")
            out += [s for s in hit if s not in out]
    return out


def _matching(tok: str) -> list[Scenario]:
    if tok == "all":
        return list(SCENARIOS.values())
    if tok == "thesis":
        return [s for s in SCENARIOS.values() if s.group in ("4.1", "4.1w", "4.2", "4.3", "4.4")]
    if tok == "sweep":
        return [s for s in SCENARIOS.values() if s.group.startswith("sweep")]
    if tok.endswith("*"):
        return [s for s in SCENARIOS.values() if s.name.startswith(tok[:-1])]
    return [s for s in SCENARIOS.values() if s.name == tok or s.group == tok]


# ---- set-points ---------------------------------------------------------------------------------
def min_jerk(t: float, t0: float, t1: float, a: float, b: float) -> tuple[float, float, float]:
    """Minimum-jerk move a -> b over [t0, t1]: (position, velocity, acceleration)."""
    if t <= t0:
        return a, 0.0, 0.0
    if t >= t1:
        return b, 0.0, 0.0
    T = t1 - t0
    s = (t - t0) / T
    d = b - a
    return (a + d * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5),
            d * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T,
            d * (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2)


DIP_DEPTH = 0.15      # m of descent in 4.1 (and the sweeps in 4.1 conditions)
DIP_TIME = 2.0        # s, its duration


@functools.cache
def dip_start() -> float:
    """Start of 4.1's descent (s) so that the hanging canister's bottom (0.35 m below the CM at Z = 0)
    reaches the surface (0.40 m below) -- one third of the 0.15 m descent -- at exactly t = 10 s."""
    # scipy.optimize is imported here, not at the top: it costs ~0.6 s and `slung-sitl` imports every
    # command's module at start-up (the emulator's start-to-armable time); only this root needs it.
    from scipy.optimize import brentq

    s = brentq(lambda s: 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5 - (0.05 / DIP_DEPTH), 0.0, 1.0)
    return 10.0 - s * DIP_TIME


TRAJ_XY = (2.0, 8.0, 1.0, 0.5)    # t0, t1, X, Y of 4.3's horizontal move
TRAJ_Z = (10.0, 16.0, -0.5)       # t0, t1, Z of 4.3's descent


def reference(scn: Scenario, t: float):
    """(pos, vel, acc, attitude) set-point of a scenario at sim time t: ENU m, m/s, m/s^2 and
    ``(phi, theta)`` rad for the attitude scenarios (X/Y loops off), else None."""
    z = np.zeros(3)
    if scn.kind == "attitude" and scn.group in ("4.1w", "sweep-phi"):
        return np.zeros(3), z, z, ((scn.size if t >= 0.0 else 0.0), 0.0)
    if scn.kind == "attitude":
        t0 = dip_start()
        zd, vz, az = min_jerk(t, t0, t0 + DIP_TIME, 0.0, -DIP_DEPTH)
        return np.array([0.0, 0.0, zd]), np.array([0.0, 0.0, vz]), np.array([0.0, 0.0, az]), (scn.size, 0.0)
    if scn.kind == "step":
        return np.array([scn.size if t >= 0.0 else 0.0, 0.0, 0.0]), z, z, None
    if scn.kind == "hold":
        return z.copy(), z, z, None
    # trajectory
    t0, t1, X, Y = TRAJ_XY
    x, vx, ax = min_jerk(t, t0, t1, 0.0, X)
    y, vy, ay = min_jerk(t, t0, t1, 0.0, Y)
    zt0, zt1, Z = TRAJ_Z
    zz, vz, az = min_jerk(t, zt0, zt1, 0.0, Z)
    return np.array([x, y, zz]), np.array([vx, vy, vz]), np.array([ax, ay, az]), None


def step_spec(scn: Scenario, ax: str):
    """(y0, y1, t0, t_end) of the step commanded on an axis (the window its rise, overshoot and
    settling are measured over; t_end None: to the end), or None if the axis is only held."""
    if scn.kind == "attitude" and ax == "phi":
        return 0.0, scn.size, 0.0, scn.t_dist
    if scn.kind == "step" and ax == "X":
        return 0.0, scn.size, 0.0, scn.t_dist
    if scn.kind == "trajectory":
        if ax == "X":
            return 0.0, TRAJ_XY[2], TRAJ_XY[0], TRAJ_Z[0]
        if ax == "Y":
            return 0.0, TRAJ_XY[3], TRAJ_XY[0], TRAJ_Z[0]
        if ax == "Z":
            return 0.0, TRAJ_Z[2], TRAJ_Z[0], None
    return None
