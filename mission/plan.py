"""The sampling-mission YAML format: parse, validate, turn into mission items.

See docs/missions.md for the format. Every problem is reported as ``field.path: message`` (e.g.
``samples[1].volume_ml: 600 mL exceeds the 387 mL the vehicle can lift at 11.1 V ...``); unknown keys
are errors, never ignored.

The lift limit comes from ``physics.lift.max_fill_ml(battery_voltage) -> mL`` (imported lazily) or from
the ``max_fill_ml`` callable passed in (tests inject one). The water bodies come from the site
(``physics.site.DEFAULT_SITE`` unless a ``water:`` section or a ``site`` argument gives others).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from mission.formats import Fence
from mission.geometry import distance_to_polygon_edge, point_in_polygon
from mission.items import LOAD_CENTRE_M, MIN_TRANSIT_ALT_M, Cmd, Frame, MissionItem

TOP_KEYS = {"name", "home", "transit_alt_m", "takeoff_alt_m", "speed_mps", "battery_v", "fence", "water",
            "samples", "return"}
SAMPLE_KEYS = {"name", "lat", "lon", "east_m", "north_m", "volume_ml", "depth_m", "max_time_s", "radius_m"}
FENCE_KEYS = {"alt_max_m", "radius_m", "polygon"}
WATER_KEYS = {"name", "polygon", "surface_alt_m", "depth_m"}
HOME_KEYS = {"lat", "lon", "alt"}
DEFAULT_BATTERY_V = 11.5        # the voltage the lift margin is checked at: a 3S pack about half used, under load
DEFAULT_FENCE_ALT = 60.0        # FENCE_ALT_MAX default
WATER_MARGIN_M = 1.0            # besides the hold radius, keep this far from the shore




@dataclass
class WaterBody:
    name: str
    polygon_enu: list[tuple[float, float]]
    surface_z: float   # m relative to home ground
    bottom_z: float


@dataclass
class Plan:
    """A validated (or not) sampling plan. ``items`` is filled only when ``errors`` is empty."""

    name: str = ""
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    items: list[MissionItem] = field(default_factory=list)
    fence: Fence = field(default_factory=Fence)
    speed_mps: float = 3.0

    @property
    def ok(self) -> bool:
        return not self.errors


def _default_params() -> dict[str, float]:
    from mission.params import MISSION_PARAMS

    return {d.name: d.default for d in MISSION_PARAMS}


def _param_def(name: str):
    from mission.params import MISSION_PARAMS

    return next(d for d in MISSION_PARAMS if d.name == name)


def default_max_fill_ml() -> Callable[[float], float] | None:
    """``physics.lift.max_fill_ml`` if it exists (None otherwise)."""
    try:
        from physics.lift import max_fill_ml
    except ImportError:
        return None
    return max_fill_ml


def site_water(site) -> list[WaterBody]:
    return [WaterBody(n, list(p), s, b) for n, p, s, b in site.water_enu()]




class _V:
    """Collects errors with field paths."""

    def __init__(self):
        self.errors: list[str] = []

    def err(self, path: str, msg: str) -> None:
        self.errors.append(f"{path}: {msg}")

    def keys(self, d: dict, allowed: set[str], path: str) -> None:
        for k in d:
            if k not in allowed:
                self.err(f"{path}.{k}" if path else str(k),
                         f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def num(self, d: dict, key: str, path: str, default=None, lo=None, hi=None, units: str = "",
            required: bool = False, lo_open: bool = False):
        p = f"{path}.{key}" if path else key
        if key not in d or d[key] is None:
            if required:
                self.err(p, "missing")
            return default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            self.err(p, f"{v!r} is not a number")
            return default
        v = float(v)
        u = f" {units}" if units else ""
        if lo is not None and (v <= lo if lo_open else v < lo):
            self.err(p, f"{v:g}{u} must be {'>' if lo_open else '>='} {lo:g}{u}")
            return default
        if hi is not None and v > hi:
            self.err(p, f"{v:g}{u} must be <= {hi:g}{u}")
            return default
        return v


def parse_plan(doc: Any, *, site=None, max_fill_ml: Callable[[float], float] | None = None,
               params: dict[str, float] | None = None, check_lift: bool = True) -> Plan:
    """Validate a loaded YAML document and build the mission items.

    ``site``: a :class:`physics.site.Site` (default ``DEFAULT_SITE``): its home is "current" home and its
    water bodies are where samples may be taken (a ``water:`` section replaces them). ``max_fill_ml``:
    ``f(voltage) -> mL`` (default ``physics.lift.max_fill_ml``; if neither exists the lift check is
    skipped with a warning). ``params``: SAMPLE_* values (defaults from the table).
    """
    from physics.geo import LocalFrame

    if site is None:
        from physics.site import DEFAULT_SITE as site
    prm = _default_params()
    prm.update(params or {})
    plan = Plan()
    v = _V()
    if not isinstance(doc, dict):
        plan.errors.append(f"top level: expected a mapping of keys (name, home, samples, ...), got "
                           f"{type(doc).__name__}")
        return plan
    v.keys(doc, TOP_KEYS, "")
    plan.name = str(doc.get("name", "") or "")

    # home
    home = doc.get("home", "current")
    if home == "current" or home is None:
        hlat, hlon, halt = site.home[:3]
    elif isinstance(home, dict):
        v.keys(home, HOME_KEYS, "home")
        hlat = v.num(home, "lat", "home", lo=-90, hi=90, units="deg", required=True)
        hlon = v.num(home, "lon", "home", lo=-180, hi=180, units="deg", required=True)
        halt = v.num(home, "alt", "home", default=site.home[2], lo=-500, hi=9000, units="m")
        if hlat is None or hlon is None:
            plan.errors = v.errors
            return plan
    else:
        v.err("home", f"{home!r}: expected 'current' or a mapping with lat, lon, alt")
        plan.errors = v.errors
        return plan
    frame = LocalFrame(hlat, hlon, halt)

    # fence
    fence_alt = DEFAULT_FENCE_ALT
    fence_r = None
    fence_poly_ll: list[tuple[float, float]] = []
    fd = doc.get("fence")
    if fd is not None:
        if not isinstance(fd, dict):
            v.err("fence", "expected a mapping (alt_max_m, radius_m, polygon)")
        else:
            v.keys(fd, FENCE_KEYS, "fence")
            fence_alt = v.num(fd, "alt_max_m", "fence", default=DEFAULT_FENCE_ALT, lo=2, hi=1000, units="m")
            fence_r = v.num(fd, "radius_m", "fence", lo=5, hi=10000, units="m")
            if "polygon" in fd:
                fence_poly_ll = _latlon_list(v, fd["polygon"], "fence.polygon")
    fence_poly = [frame.to_enu(la, lo, halt)[:2] for la, lo in fence_poly_ll]
    plan.fence = Fence(fence_alt if fd is not None else None,
                       ((hlat, hlon, fence_r),) if fence_r else (),
                       (tuple(fence_poly_ll),) if fence_poly_ll else ())

    # water
    if "water" in doc:
        waters = []
        wl = doc["water"]
        if not isinstance(wl, list) or not wl:
            v.err("water", "expected a non-empty list of water bodies")
        else:
            for k, w in enumerate(wl):
                p = f"water[{k}]"
                if not isinstance(w, dict):
                    v.err(p, "expected a mapping (name, polygon, surface_alt_m, depth_m)")
                    continue
                v.keys(w, WATER_KEYS, p)
                poly = _latlon_list(v, w.get("polygon"), f"{p}.polygon")
                surf = v.num(w, "surface_alt_m", p, default=halt, lo=-500, hi=9000, units="m")
                depth = v.num(w, "depth_m", p, default=1.0, lo=0, hi=11000, units="m", lo_open=True)
                if poly:
                    waters.append(WaterBody(str(w.get("name", p)), [frame.to_enu(a, b, halt)[:2] for a, b in poly],
                                            surf - halt, surf - halt - depth))
    else:
        waters = [WaterBody(w.name, [_shift(frame, site, xy) for xy in w.polygon_enu], w.surface_z, w.bottom_z)
                  for w in site_water(site)]

    # flight
    transit = v.num(doc, "transit_alt_m", "", lo=MIN_TRANSIT_ALT_M, hi=1000, units="m", required=True)
    if transit is not None and fence_alt is not None and transit > fence_alt:
        v.err("transit_alt_m", f"{transit:g} m is above the fence altitude {fence_alt:g} m")
    takeoff = v.num(doc, "takeoff_alt_m", "", default=transit, lo=MIN_TRANSIT_ALT_M, hi=1000, units="m")
    if takeoff is not None and fence_alt is not None and takeoff > fence_alt:
        v.err("takeoff_alt_m", f"{takeoff:g} m is above the fence altitude {fence_alt:g} m")
    speed = v.num(doc, "speed_mps", "", default=3.0, lo=0.2, hi=20.0, units="m/s")
    plan.speed_mps = speed if speed is not None else 3.0
    batt = v.num(doc, "battery_v", "", default=DEFAULT_BATTERY_V, lo=6.0, hi=60.0, units="V")
    ret = doc.get("return", "rtl")
    if ret not in ("rtl", "land"):
        v.err("return", f"{ret!r}: expected 'rtl' (RETURN_TO_LAUNCH) or 'land' (fly home, LAND)")

    # lift limit
    liftable = None
    margin = prm["SAMPLE_LIFT_MARG"]
    if check_lift:
        fn = max_fill_ml or default_max_fill_ml()
        if fn is None:
            plan.warnings.append("lift margin not checked: physics.lift.max_fill_ml is not available")
        elif batt is not None:
            liftable = float(fn(batt))

    # samples
    samples = doc.get("samples")
    sample_items: list[tuple] = []
    if not isinstance(samples, list) or not samples:
        v.err("samples", "expected a non-empty list of sample points")
        samples = []
    vol_d, depth_d, time_d, rad_d = (_param_def(n) for n in ("SAMPLE_VOLUME", "SAMPLE_DEPTH",
                                                             "SAMPLE_TIME_MAX", "SAMPLE_RADIUS"))
    max_depth = LOAD_CENTRE_M - prm["SAMPLE_MIN_RNG"]
    for k, sd in enumerate(samples):
        p = f"samples[{k}]"
        if not isinstance(sd, dict):
            v.err(p, "expected a mapping (lat/lon or east_m/north_m, volume_ml, depth_m, max_time_s)")
            continue
        v.keys(sd, SAMPLE_KEYS, p)
        n_err = len(v.errors)
        has_ll = "lat" in sd or "lon" in sd
        has_en = "east_m" in sd or "north_m" in sd
        if has_ll and has_en:
            v.err(p, "give either lat/lon or east_m/north_m, not both")
            continue
        if has_ll:
            lat = v.num(sd, "lat", p, lo=-90, hi=90, units="deg", required=True)
            lon = v.num(sd, "lon", p, lo=-180, hi=180, units="deg", required=True)
            if lat is None or lon is None:
                continue
            e, n, _ = frame.to_enu(lat, lon, halt)
        elif has_en:
            e = v.num(sd, "east_m", p, default=0.0, lo=-20000, hi=20000, units="m")
            n = v.num(sd, "north_m", p, default=0.0, lo=-20000, hi=20000, units="m")
            if e is None or n is None:
                continue
            lat, lon, _ = frame.to_geodetic(e, n, 0.0)
        else:
            v.err(p, "no position: give lat/lon or east_m/north_m (offsets from home)")
            continue
        vol = v.num(sd, "volume_ml", p, default=vol_d.default, lo=vol_d.min, hi=vol_d.max, units="mL")
        depth = v.num(sd, "depth_m", p, default=depth_d.default, lo=0.0, hi=depth_d.max, units="m", lo_open=True)
        tmax = v.num(sd, "max_time_s", p, default=time_d.default, lo=time_d.min, hi=time_d.max, units="s")
        rad = v.num(sd, "radius_m", p, default=rad_d.default, lo=rad_d.min, hi=rad_d.max, units="m")
        if depth is not None and depth > max_depth + 1e-9:
            v.err(f"{p}.depth_m", f"{depth:g} m cannot be reached: the canister's centre hangs "
                                  f"{LOAD_CENTRE_M:g} m below the quad, which stays SAMPLE_MIN_RNG "
                                  f"{prm['SAMPLE_MIN_RNG']:g} m above the water (at most {max_depth:.2f} m)")
        if vol is not None and liftable is not None:
            limit = liftable * (1.0 - _param_def("SAMPLE_LIFT_MARG").si(margin))
            if vol > limit:
                v.err(f"{p}.volume_ml", f"{vol:g} mL exceeds the {limit:.0f} mL the vehicle can lift at "
                                        f"{batt:g} V ({liftable:.0f} mL less the {margin:g}% SAMPLE_LIFT_MARG "
                                        f"reserve)")
        where = f"({e:.1f} m east, {n:.1f} m north of home)"
        body = next((w for w in waters if point_in_polygon((e, n), w.polygon_enu)), None)
        if body is None:
            if waters:
                near = min(waters, key=lambda w: distance_to_polygon_edge((e, n), w.polygon_enu))
                d = distance_to_polygon_edge((e, n), near.polygon_enu)
                v.err(p, f"sample point {where} is not over water (nearest: {near.name}, {d:.0f} m away)")
            else:
                v.err(p, f"sample point {where} is not over water (the site has no water bodies)")
        else:
            shore = distance_to_polygon_edge((e, n), body.polygon_enu)
            need = (rad or 0.0) + WATER_MARGIN_M
            if shore < need:
                v.err(p, f"sample point {where} is {shore:.1f} m from the shore of {body.name}; keep at "
                         f"least {need:g} m (radius_m + {WATER_MARGIN_M:g} m)")
            if depth is not None and body.surface_z - body.bottom_z < depth + 0.05:
                v.err(f"{p}.depth_m", f"{depth:g} m: {body.name} is only {body.surface_z - body.bottom_z:g} m deep")
        if fence_r is not None and math.hypot(e, n) + (rad or 0.0) > fence_r:
            v.err(p, f"sample point {where} is {math.hypot(e, n):.0f} m from home, outside fence.radius_m "
                     f"{fence_r:g} m")
        if fence_poly and not point_in_polygon((e, n), fence_poly):
            v.err(p, f"sample point {where} is outside fence.polygon")
        if len(v.errors) == n_err:  # degE7 resolution, as MISSION_ITEM_INT carries it
            sample_items.append((round(lat, 7), round(lon, 7), vol, depth, tmax, rad))

    plan.errors = v.errors
    if plan.errors:
        return plan
    hlat, hlon = round(hlat, 7), round(hlon, 7)
    it: list[MissionItem] = [MissionItem(0, int(Cmd.NAV_WAYPOINT), int(Frame.GLOBAL), x=hlat, y=hlon, z=halt)]

    def add(cmd, frame_, **kw):
        it.append(MissionItem(len(it), int(cmd), int(frame_), **kw))

    add(Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=takeoff)
    add(Cmd.DO_CHANGE_SPEED, Frame.MISSION, param1=1.0, param2=speed, param3=-1.0)
    for lat, lon, vol, depth, tmax, rad in sample_items:
        add(Cmd.SAMPLE, Frame.GLOBAL_RELATIVE_ALT, param1=vol, param2=depth, param3=tmax, param4=rad,
            x=lat, y=lon, z=transit)
    if ret == "rtl":
        add(Cmd.NAV_RETURN_TO_LAUNCH, Frame.MISSION)
    else:
        add(Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=transit)
        add(Cmd.NAV_LAND, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=0.0)
    plan.items = it
    return plan


def _shift(frame, site, xy):
    """A site-frame ENU point expressed in ``frame`` (the plan's home may differ from the site's)."""
    sf = site.frame
    if (sf.lat0, sf.lon0, sf.alt0) == (frame.lat0, frame.lon0, frame.alt0):
        return xy
    lat, lon, _ = sf.to_geodetic(xy[0], xy[1], 0.0)
    return frame.to_enu(lat, lon, sf.alt0)[:2]


def _latlon_list(v: _V, raw, path: str) -> list[tuple[float, float]]:
    if not isinstance(raw, list) or len(raw) < 3:
        v.err(path, "expected a list of at least 3 [lat, lon] points")
        return []
    out = []
    for k, pt in enumerate(raw):
        if not (isinstance(pt, (list, tuple)) and len(pt) == 2
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in pt)):
            v.err(f"{path}[{k}]", f"{pt!r}: expected [lat, lon]")
            return []
        la, lo = float(pt[0]), float(pt[1])
        if not (-90 <= la <= 90 and -180 <= lo <= 180):
            v.err(f"{path}[{k}]", f"[{la}, {lo}] is not a latitude/longitude")
            return []
        out.append((la, lo))
    return out


def check_items_over_water(items: Sequence[MissionItem], *, site=None, max_fill_ml=None,
                           battery_v: float = DEFAULT_BATTERY_V, params: dict | None = None) -> list[str]:
    """Plan-level checks of an item list (read from .waypoints/.plan): SAMPLE items over the site's
    water and within the lift limit, on top of :func:`mission.validate.validate_items`."""
    from mission.validate import validate_items

    if site is None:
        from physics.site import DEFAULT_SITE as site
    prm = _default_params()
    prm.update(params or {})
    errs = validate_items(items, params)
    waters = site_water(site)
    frame = site.frame
    fn = max_fill_ml or default_max_fill_ml()
    liftable = float(fn(battery_v)) if fn is not None else None
    for it in items[1:]:
        if int(it.command) != Cmd.SAMPLE:
            continue
        e, n, _ = frame.to_enu(it.x, it.y, frame.alt0)
        if not any(point_in_polygon((e, n), w.polygon_enu) for w in waters):
            errs.append(f"item {it.seq} (SAMPLE): sample point ({e:.1f} m east, {n:.1f} m north of the site's "
                        f"home) is not over water")
        vol = it.param1 if it.param1 > 0 else prm["SAMPLE_VOLUME"]
        if liftable is not None:
            limit = liftable * (1.0 - _param_def("SAMPLE_LIFT_MARG").si(prm["SAMPLE_LIFT_MARG"]))
            if vol > limit:
                errs.append(f"item {it.seq} (SAMPLE) param1: {vol:g} mL exceeds the {limit:.0f} mL the vehicle "
                            f"can lift at {battery_v:g} V")
    return errs
