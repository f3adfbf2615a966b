"""One experiment run: the plant, ideal sensors and one controller of a scenario, flown through
``autopilot.loop.ControlLoop`` against the scenario's set-points, watched for ditching and divergence.

Sim time only (no wall clock), seeded generators: the same (scenario, controller, seed) gives the
same arrays bit for bit. SI units, ENU world frame.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller
from autopilot.loop import ControlLoop
from physics import Environment, Noise, Plant, PlantParams, box_water
from physics.environment import THESIS_CURRENT, THESIS_WIND
from slung_sitl.experiments.scenarios import Scenario, reference

RECORD_EVERY = 5            # control ticks per recorded sample (500 Hz control -> 100 Hz record)
CONTROL_HZ = 500.0          # the controllers' rate in every experiment
STOP_TILT = 1.5             # rad: the run is stopped early
STOP_POS = 20.0             # m: horizontal error at which a position run is stopped early


def environment(scn: Scenario) -> Environment:
    """The thesis' wind and current (switched on at ``t_dist`` in 4.2 / 4.1w conditions), the
    scenario's noise and a pool wide enough to be a lake, surface at ``scn.surface``."""
    wind, current = THESIS_WIND, THESIS_CURRENT
    if scn.group in ("4.2", "4.4", "sweep-x"):
        wind, current = replace(wind, t_on=scn.t_dist), replace(current, t_on=scn.t_dist)
    elif scn.group in ("4.1w", "sweep-phi"):
        current = replace(current, t_on=scn.t_dist)
    noise = Noise(scn.noise_power, scn.noise_ts) if scn.noise_ts > 0 else Noise()
    pool = box_water(-5000.0, 5000.0, -5000.0, 5000.0, surface_z=scn.surface, bottom_z=scn.surface - 20.0)
    return Environment(wind=wind, current=current, water=(pool,), noise=noise)


def setpoint_fn(scn: Scenario):
    """``setpoint(t) -> Setpoint`` of a scenario (the last one is reused while t does not change)."""
    cache: dict[float, Setpoint] = {}

    def setpoint(t: float) -> Setpoint:
        sp = cache.get(t)
        if sp is None:
            pos, vel, acc, att = reference(scn, t)
            sp = Setpoint(pos=pos, vel=vel, acc=acc, yaw=0.0, attitude=att, max_tilt=scn.max_tilt)
            cache.clear()
            cache[t] = sp
        return sp
    return setpoint


def build(scn: Scenario, ctrl: str, seed: int = 1):
    """(harness, set-point function, plant parameters) of one run, the quad trimmed in hover at the
    origin (from t = -warmup), canister full or empty as the scenario says."""
    params = PlantParams.from_seed()
    plant = Plant(params, environment(scn), rng=np.random.default_rng(seed))
    sensors = Sensors(plant, SensorConfig.ideal(), rng=np.random.default_rng(seed + 1000))
    fill = params.canister_volume if scn.fill == "full" else 0.0
    s0, v0 = plant.trim_hover((0.0, 0.0, 0.0), yaw=0.0, fill_volume=fill)
    if scn.warmup > 0:
        s0 = s0.replace(t=-scn.warmup)
    over = {}
    if scn.xy_gain != 1.0:
        g = make_controller(ctrl).g
        pre = "PID" if ctrl == "PID" else "ADRC"
        over = {f"{pre}_P_XY": g[f"{pre}_P_XY"] * scn.xy_gain, f"{pre}_D_XY": g[f"{pre}_D_XY"] * scn.xy_gain ** 0.5}
    h = ControlLoop(plant, make_controller(ctrl, **over), sensors, physics_hz=round(1.0 / plant.dt),
                    control_hz=CONTROL_HZ)
    h.reset(s0, volts=v0)       # bumpless start from the trim voltages (as tests/autopilot/flight_util)
    return h, setpoint_fn(scn), params


class Watch:
    """The harness' ``stop`` callback: stops a run whose quad is on the water (ditched), tilted beyond
    ``STOP_TILT``, non-finite, or (position scenarios) beyond ``STOP_POS``; says which and when."""

    def __init__(self, scn: Scenario):
        self.pos_mode = scn.kind != "attitude"
        self.ditched = False
        self.diverged = False
        self.reason = ""

    @property
    def stopped(self) -> bool:
        return self.ditched or self.diverged

    def __call__(self, h) -> bool:
        s = h.state
        if s.landed:
            self.ditched = True
            self.reason = f"quad on the water at t = {s.t:.2f} s"
            return True
        e = s.euler
        if not (abs(e[0]) < STOP_TILT and abs(e[1]) < STOP_TILT) or not np.all(np.isfinite(e)):
            self.diverged = True
            self.reason = f"tilt beyond {STOP_TILT} rad at t = {s.t:.2f} s"
            return True
        if self.pos_mode:
            p = s.pos
            if abs(p[0]) > STOP_POS + 5 or abs(p[1]) > STOP_POS or abs(p[2]) > STOP_POS:
                self.diverged = True
                self.reason = f"position beyond {STOP_POS} m at t = {s.t:.2f} s"
                return True
        return False


def simulate(scn: Scenario, ctrl: str, seed: int = 1, duration: float | None = None) -> dict:
    """Fly one scenario with one controller (``duration`` caps the recorded part, s); returns the
    harness' recorded arrays (t >= 0, every ``RECORD_EVERY`` ticks), the references on that grid
    (``ref_pos`` m, ``ref_att`` rad, NaN where not commanded), ``fill_ml`` at the end and the run's
    flags (``_ditched``, ``_diverged``, ``_reason``, ``_t_end``, ``_duration``, ``_surface``,
    ``_r_load``)."""
    h, sp, params = build(scn, ctrl, seed)
    watch = Watch(scn)
    if scn.warmup > 0:
        h.run(sp, scn.warmup, record=False, stop=watch)
    dur = scn.duration if duration is None else min(duration, scn.duration)
    rec = h.run(sp, dur, record=RECORD_EVERY, stop=watch) if not watch.stopped else None
    if rec is None or len(rec["t"]) == 0:
        rec = h.run(sp, 0.0, record=1)
    t = rec["t"]
    rec["ref_pos"] = np.array([reference(scn, ti)[0] for ti in t])
    if scn.kind == "attitude":
        rec["ref_att"] = np.tile([scn.size, 0.0, 0.0], (len(t), 1))
    else:
        rec["ref_att"] = np.full((len(t), 3), np.nan)
    rec["fill_ml"] = np.array([h.state.fill_volume * 1e6])
    rec.update({"_ditched": watch.ditched, "_diverged": watch.diverged, "_reason": watch.reason,
                "_t_end": float(h.t), "_duration": dur, "_surface": scn.surface,
                "_r_load": params.canister_radius})
    return rec
