"""The SITL assembly: plant + sensors + controllers on one fixed-rate clock
(:class:`autopilot.loop.ControlLoop`), wrapped as a :class:`autopilot.vehicle.Vehicle` (``build_vehicle``)."""
from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from autopilot import config as cfgmod
from autopilot.control import table
from autopilot.control.common import Frame
from autopilot.control.sensors import SensorConfig, Sensors
from autopilot.control.switching import SwitchingController
from autopilot.loop import ControlLoop
from autopilot.params import ParamStore
from autopilot.scenario import Scenario
from mission.fileio import atomic_write_text, remove_stale_temporaries
from mission.status import Result, Severity
from autopilot.vehicle import Vehicle
from mission.items import MissionItem, upgrade_legacy_samples
from physics import Plant


class SimVehicle(Vehicle):
    """A :class:`Vehicle` that persists its mission, fence and rally points in the state dir
    (``mission.json``, ``fence.json``, ``rally.json``).

    Memory and disk agree: an accepted list is written (atomically) *before* it replaces the one in
    force; if it cannot be written it is refused (MAV_MISSION_ERROR, a STATUSTEXT at ERROR, the
    storage fault in ``storage_faults``) and the previous list stays in force."""

    mission_path: Path | None = None
    state_dir: Path | None = None
    KINDS = ("mission", "fence", "rally")       # what is kept, each as STATE_DIR/<kind>.json

    def _persist(self, kind: str, check, store, items) -> Result:
        path = self.mission_path if kind == "mission" else (self.state_dir / f"{kind}.json" if self.state_dir else None)
        if path is None:
            return store(self, items)
        r = check(items)
        if not r.ok:
            return r
        try:
            atomic_write_text(path, json.dumps([asdict(i) for i in items], indent=1) + "\n")
        except OSError as e:
            why = f"{path.name}: {e.strerror or e}"
            self.storage_faults[kind] = why
            self.say(f"{kind.capitalize()} not saved, previous {kind} kept: {why}", Severity.ERROR)
            return Result.failed(f"{kind} could not be saved ({why})")
        self.storage_faults.pop(kind, None)
        return store(self, items)

    def set_mission(self, items):
        return self._persist("mission", self.check_mission, Vehicle.set_mission, items)

    def set_fence(self, items):
        return self._persist("fence", self.check_fence, Vehicle.set_fence, items)

    def set_rally(self, items):
        return self._persist("rally", self.check_rally, Vehicle.set_rally, items)


def _stored_items(path: Path) -> list[MissionItem]:
    """The items a state dir's ``<kind>.json`` holds (ValueError/TypeError/OSError if unreadable)."""
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
        raise ValueError("not a list of items")
    return [MissionItem(**d) for d in data]


def build_vehicle(config_path=None, controller="adrc", seed: int | None = None, home=None, state_dir=None,
                  sysid: int | None = None, config: cfgmod.SimConfig | None = None,
                  sensors: str = "realistic", stored: dict | None = None, faults=None) -> SimVehicle:
    """The emulated vehicle, landed at home with the canister beside it, motors off.

    Parameters come from the table's defaults, then the state dir's stored values, then the config
    file's ``params``; ``controller`` ("adrc" | "pid") and ``sysid`` override CTRL_TYPE and
    SYSID_THISMAV when given (None: the parameter's value stands), ``seed`` the config's ``sim.seed``.
    ``home`` = (lat, lon, alt_amsl, heading_deg) overrides the site's home; the water bodies keep
    their geodetic place. ``sensors`` "realistic" (parameter defaults) or "ideal" (truth). ``stored``:
    parameter values as a state dir holds them, for a restart without one (:func:`restart`); ``faults``: a
    fault file's path or a :class:`autopilot.scenario.Scenario` (applied in simulation time)."""
    cfg = config or cfgmod.load(config_path)
    site = cfg.site
    if home is not None:
        site = site.with_home(home)
        cfg = replace(cfg, site=site, environment=cfg.environment.with_water(site.water_bodies()))
    seed = cfg.seed if seed is None else int(seed)
    ss = np.random.SeedSequence(seed)
    rng_plant, rng_sensors, rng_faults = (np.random.default_rng(s) for s in ss.spawn(3))  # (the first two as ever)
    scenario = Scenario.load(faults) if isinstance(faults, (str, Path)) else faults
    plant = Plant(cfg.plant, cfg.environment, rng=rng_plant)
    state_dir = Path(state_dir) if state_dir else None
    removed = remove_stale_temporaries(state_dir) if state_dir else []
    params = ParamStore(path=(state_dir / "params.json") if state_dir else None)
    for k, v in (stored or {}).items():
        params.set(k, v, persist=False)
    for k, v in cfg.params.items():
        params.set(k, v, persist=False)
    if sysid is not None:
        params.set("SYSID_THISMAV", sysid, persist=False)
    if controller is not None:
        params.set("CTRL_TYPE", table.parse(controller), persist=False)
    scfg = SensorConfig.from_params(params) if sensors == "realistic" else SensorConfig.ideal()
    sens = Sensors(plant, scfg, rng=rng_sensors)
    ctrl = SwitchingController(Frame.from_plant(cfg.plant), params, initial=int(params["CTRL_TYPE"]))
    psi = math.atan2(math.cos(math.radians(site.home[3])), math.sin(math.radians(site.home[3])))
    state0 = plant.on_ground((0.0, 0.0), yaw=psi,
                             load_offset=(-0.2 * math.cos(psi), -0.2 * math.sin(psi)))
    # SCHED_LOOP_RATE (as ArduCopter: read at start) overrides the config's sim.control_hz when it is a
    # valid rate: an integer divisor of the physics rate and a multiple of the navigation rate
    control_hz, rate_note = cfg.control_hz, ""
    rate = int(params["SCHED_LOOP_RATE"])
    if rate != control_hz:
        if cfg.physics_hz % rate == 0 and rate % cfg.nav_hz == 0:
            control_hz = rate
        else:
            rate_note = (f"SCHED_LOOP_RATE {rate} Hz ignored: it must divide the physics rate "
                         f"{cfg.physics_hz} Hz and be a multiple of {cfg.nav_hz} Hz; using {control_hz} Hz")
    params.set("SCHED_LOOP_RATE", control_hz, persist=False)
    loop = ControlLoop(plant, ctrl, sens, cfg.physics_hz, control_hz, state=state0)
    v = SimVehicle(loop, params, site.frame, nav_hz=cfg.nav_hz, plant_params=cfg.plant,
                   water=cfg.environment.water, rng=rng_faults, configured_params=set(cfg.params), scenario=scenario)
    if rate_note:
        v.say(rate_note, 4)
    v.site = site
    v.config = cfg
    v.seed = seed
    v.origin = site.frame
    if state_dir:
        v.state_dir = state_dir
        v.mission_path = state_dir / "mission.json"
        for w in params.load_warnings:
            v.say(w, 4)
        if removed:
            v.say(f"Removed {len(removed)} stale temporary file(s) from {state_dir}", 6)
        for kind in SimVehicle.KINDS:
            path = state_dir / f"{kind}.json"
            if not path.exists():
                continue
            try:
                items = _stored_items(path)
                if kind == "mission":
                    items, notes = upgrade_legacy_samples(items)  # stored before 0.2
                    for note in notes:
                        v.say(f"Stored mission: {note}", 5)
                r = getattr(Vehicle, f"set_{kind}")(v, items)     # already on disk: do not rewrite it
                if not r.ok:
                    v.say(f"Stored {kind} refused: {r.reason}", 4)
            except (OSError, ValueError, TypeError, RecursionError) as e:
                v.say(f"Stored {kind} unreadable, ignored: {e}", 4)
    return v


def restart(old: Vehicle, build) -> Vehicle:
    """The vehicle ``old`` restarted (PREFLIGHT_REBOOT_SHUTDOWN): ``build(stored)`` builds the new one
    from the state dir, as at a start; without a state dir ``stored`` is what the old one would have
    stored (its parameters as :meth:`ParamStore.stored_values` says: the defaults after a reset), and the
    new one gets its mission, fence and rally points too, as a board keeps its storage across a reboot.
    The flight-end hooks go over to the new vehicle."""
    keep = old.params.path is None
    new = build(old.params.stored_values() if keep else None)
    if keep and len(old.get_mission()) > 1:
        Vehicle.set_mission(new, old.get_mission())
    if keep:
        Vehicle.set_fence(new, old.get_fence())
        Vehicle.set_rally(new, old.get_rally())
    new.flight_end_hooks.extend(old.flight_end_hooks)
    return new
