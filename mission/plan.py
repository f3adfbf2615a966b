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

from mission.geofence import (GeoFence, RallyPoint, Zone, breach_at, fence_problems, grown, local_zones, numbered,
                              polygon_problem)
from mission.items import LOAD_CENTRE_M, LOAD_HANG_M, MIN_TRANSIT_ALT_M, Cmd, Frame, MissionItem, sample_anchor
from mission.params import MISSION_PARAMS
from mission.validate import validate_items
from physics.environment import WaterBody
from physics.geo import LocalFrame
from physics.lift import max_fill_ml as default_max_fill
from physics.schema import Field
from physics.site import ALT, DEFAULT_SITE, DEPTH, LAT, LON

TOP_KEYS = {"name", "home", "transit_alt_m", "takeoff_alt_m", "speed_mps", "battery_v", "fence", "water",
            "samples", "return", "rally"}
SAMPLE_KEYS = {"name", "lat", "lon", "east_m", "north_m", "volume_ml", "depth_m", "max_time_s", "radius_m"}
FENCE_KEYS = {"alt_max_m", "radius_m", "polygon", "pond", "exclude"}
ZONE_KEYS = {"polygon", "lat", "lon", "east_m", "north_m", "radius_m"}
RALLY_KEYS = {"lat", "lon", "east_m", "north_m", "alt_m"}
WATER_KEYS = {"name", "polygon", "surface_alt_m", "depth_m"}
HOME_KEYS = {"lat", "lon", "alt"}
DEFAULT_BATTERY_V = 11.5        # the voltage the lift margin is checked at: a 3S pack about half used, under load
DEFAULT_FENCE_ALT = 60.0        # FENCE_ALT_MAX default
WATER_MARGIN_M = 1.0            # besides the hold radius, keep this far from the shore

# the plan format's values (with the site's LAT, LON, ALT, DEPTH and the SAMPLE_* parameters)
F_FENCE_ALT = Field("fence.alt_max_m", "float", DEFAULT_FENCE_ALT, 2.0, 1000.0, "m", "fence altitude above home")
F_FENCE_R = Field("fence.radius_m", "float", 300.0, 5.0, 10000.0, "m", "fence radius around home")
F_ZONE_R = Field("radius_m", "float", 10.0, 0.0, 10000.0, "m", "circle radius", min_exclusive=True)
F_POND = Field("fence.pond", "float", 20.0, 0.0, 1000.0, "m", "shore margin around the water")
F_RALLY_ALT = Field("alt_m", "float", 10.0, -100.0, 1000.0, "m", "rally point altitude above home")
POND_MARGIN_M = F_POND.default   # the shore kept inside a pond fence (home is 15 m off the Round Pond)
F_TRANSIT = Field("transit_alt_m", "float", 8.0, MIN_TRANSIT_ALT_M, 1000.0, "m", "transit altitude above home")
F_SPEED = Field("speed_mps", "float", 3.0, 0.2, 20.0, "m/s", "horizontal speed")
F_BATTERY = Field("battery_v", "float", DEFAULT_BATTERY_V, 6.0, 60.0, "V", "battery voltage for the lift check")
F_OFFSET = Field("offset", "float", 0.0, -20000.0, 20000.0, "m", "offset from home")
F_SAMPLE_DEPTH = Field("depth_m", "float", 0.05, 0.0, next(d for d in MISSION_PARAMS if d.name == "SAMPLE_DEPTH").max,
                       "m", "immersion depth", min_exclusive=True)






@dataclass
class Plan:
    """A validated (or not) sampling plan. ``items`` is filled only when ``errors`` is empty."""

    name: str = ""
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    items: list[MissionItem] = field(default_factory=list)
    fence: GeoFence = field(default_factory=GeoFence)
    speed_mps: float = 3.0
    rally: list[RallyPoint] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors


def _default_params() -> dict[str, float]:
    return {d.name: d.default for d in MISSION_PARAMS}


def _param_def(name: str):
    return next(d for d in MISSION_PARAMS if d.name == name)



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

    def num(self, d: dict, key: str, path: str, field: Field, default=None, required: bool = False):
        """``d[key]`` checked against ``field`` (an error is collected and ``default`` returned)."""
        p = f"{path}.{key}" if path else key
        if key not in d or d[key] is None:
            if required:
                self.err(p, "missing")
            return default
        why = field.problem(d[key])
        if why:
            self.err(p, why)
            return default
        return float(d[key])


def parse_plan(doc: Any, *, site=None, max_fill_ml: Callable[[float], float] | None = None,
               params: dict[str, float] | None = None, check_lift: bool = True) -> Plan:
    """Validate a loaded YAML document and build the mission items.

    ``site``: a :class:`physics.site.Site` (default ``DEFAULT_SITE``): its home is "current" home and its
    water bodies are where samples may be taken (a ``water:`` section replaces them). ``max_fill_ml``:
    ``f(voltage) -> mL`` (default ``physics.lift.max_fill_ml``; if neither exists the lift check is
    skipped with a warning). ``params``: SAMPLE_* values (defaults from the table).
    """
    site = site or DEFAULT_SITE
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
        hlat = v.num(home, "lat", "home", LAT, required=True)
        hlon = v.num(home, "lon", "home", LON, required=True)
        halt = v.num(home, "alt", "home", ALT, default=site.home[2])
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
    fd = doc.get("fence")
    pond = None
    zones: list[Zone] = []
    if fd is not None:
        if not isinstance(fd, dict):
            v.err("fence", "expected a mapping (alt_max_m, radius_m, polygon, pond, exclude)")
        else:
            v.keys(fd, FENCE_KEYS, "fence")
            fence_alt = v.num(fd, "alt_max_m", "fence", F_FENCE_ALT, default=DEFAULT_FENCE_ALT)
            fence_r = v.num(fd, "radius_m", "fence", F_FENCE_R)
            if fence_r:
                zones.append(Zone(True, centre=(hlat, hlon), radius_m=fence_r, circle=True))
            if "polygon" in fd:
                poly = _latlon_list(v, fd["polygon"], "fence.polygon")
                if poly:
                    zones.append(Zone(True, tuple(poly)))
            if fd.get("pond") not in (None, False):
                pond = POND_MARGIN_M if fd["pond"] is True else v.num(fd, "pond", "fence", F_POND)
            for k, z in enumerate(_list_of_maps(v, fd.get("exclude"), "fence.exclude")):
                zones += _exclusion(v, z, f"fence.exclude[{k}]", frame, halt)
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
                surf = v.num(w, "surface_alt_m", p, ALT, default=halt)
                depth = v.num(w, "depth_m", p, DEPTH, default=1.0)
                if poly:
                    waters.append(WaterBody(str(w.get("name", p)), tuple(frame.to_enu(a, b, halt)[:2] for a, b in poly),
                                            surf - halt, surf - halt - depth))
    else:
        waters = list(site.water_bodies(frame))
    if pond is not None:
        try:
            zones.insert(0, pond_zone(waters, frame, pond))
        except ValueError as e:
            v.err("fence.pond", str(e))
    plan.fence = GeoFence(numbered(zones), alt_max_m=fence_alt if fd is not None else None)
    fence_zones = _check_fence(v, plan.fence, frame, halt)

    # flight
    transit = v.num(doc, "transit_alt_m", "", F_TRANSIT, required=True)
    if transit is not None and fence_alt is not None and transit > fence_alt:
        v.err("transit_alt_m", f"{transit:g} m is above the fence altitude {fence_alt:g} m")
    takeoff = v.num(doc, "takeoff_alt_m", "", F_TRANSIT, default=transit)
    if takeoff is not None and fence_alt is not None and takeoff > fence_alt:
        v.err("takeoff_alt_m", f"{takeoff:g} m is above the fence altitude {fence_alt:g} m")
    speed = v.num(doc, "speed_mps", "", F_SPEED, default=F_SPEED.default)
    plan.speed_mps = speed if speed is not None else 3.0
    batt = v.num(doc, "battery_v", "", F_BATTERY, default=DEFAULT_BATTERY_V)
    ret = doc.get("return", "rtl")
    if ret not in ("rtl", "land"):
        v.err("return", f"{ret!r}: expected 'rtl' (RETURN_TO_LAUNCH) or 'land' (fly home, LAND)")

    # lift limit
    liftable = None
    margin = prm["SAMPLE_LIFT_MARG"]
    if check_lift and batt is not None:
        liftable = float((max_fill_ml or default_max_fill)(batt))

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
            lat = v.num(sd, "lat", p, LAT, required=True)
            lon = v.num(sd, "lon", p, LON, required=True)
            if lat is None or lon is None:
                continue
            e, n, _ = frame.to_enu(lat, lon, halt)
        elif has_en:
            e = v.num(sd, "east_m", p, F_OFFSET, default=0.0)
            n = v.num(sd, "north_m", p, F_OFFSET, default=0.0)
            if e is None or n is None:
                continue
            lat, lon, _ = frame.to_geodetic(e, n, 0.0)
        else:
            v.err(p, "no position: give lat/lon or east_m/north_m (offsets from home)")
            continue
        vol = v.num(sd, "volume_ml", p, vol_d, default=vol_d.default)
        depth = v.num(sd, "depth_m", p, F_SAMPLE_DEPTH, default=depth_d.default)
        tmax = v.num(sd, "max_time_s", p, time_d, default=time_d.default)
        rad = v.num(sd, "radius_m", p, rad_d, default=rad_d.default)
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
        body = next((w for w in waters if w.contains(e, n)), None)
        if body is None:
            if waters:
                near = min(waters, key=lambda w: w.distance_to_shore(e, n))
                d = near.distance_to_shore(e, n)
                v.err(p, f"sample point {where} is not over water (nearest: {near.name}, {d:.0f} m away)")
            else:
                v.err(p, f"sample point {where} is not over water (the site has no water bodies)")
        else:
            shore = body.distance_to_shore(e, n)
            need = (rad or 0.0) + WATER_MARGIN_M
            if shore < need:
                v.err(p, f"sample point {where} is {shore:.1f} m from the shore of {body.name}; keep at "
                         f"least {need:g} m (radius_m + {WATER_MARGIN_M:g} m)")
            if depth is not None and body.surface_z - body.bottom_z < depth + 0.05:
                v.err(f"{p}.depth_m", f"{depth:g} m: {body.name} is only {body.surface_z - body.bottom_z:g} m deep")
        if fence_r is not None and math.hypot(e, n) + (rad or 0.0) > fence_r:
            v.err(p, f"sample point {where} is {math.hypot(e, n):.0f} m from home, outside fence.radius_m "
                     f"{fence_r:g} m")
        elif fence_zones is not None:
            zone = breach_at(fence_zones, (e, n), (0.0, 0.0), (rad or 0.0) + LOAD_HANG_M)
            if zone is not None:
                v.err(p, f"sample point {where} is {'outside' if zone.inclusion else 'inside'} the fence's "
                         f"{zone.describe()} (with its radius_m and the canister's {LOAD_HANG_M:g} m reach)")
        if len(v.errors) == n_err:  # degE7 resolution, as MISSION_ITEM_INT carries it
            sample_items.append((round(lat, 7), round(lon, 7), vol, depth, tmax, rad))

    plan.rally = [_rally_point(v, r, f"rally[{k}]", frame, halt, transit)
                  for k, r in enumerate(_list_of_maps(v, doc.get("rally"), "rally"))]
    plan.errors = v.errors
    if plan.errors:
        return plan
    plan.rally = [RallyPoint(r.lat, r.lon, r.alt_m, k) for k, r in enumerate(plan.rally)]
    hlat, hlon = round(hlat, 7), round(hlon, 7)
    it: list[MissionItem] = [MissionItem(0, int(Cmd.NAV_WAYPOINT), int(Frame.GLOBAL), x=hlat, y=hlon, z=halt)]

    def add(cmd, frame_, **kw):
        it.append(MissionItem(len(it), int(cmd), int(frame_), **kw))

    add(Cmd.NAV_TAKEOFF, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=takeoff)
    add(Cmd.DO_CHANGE_SPEED, Frame.MISSION, param1=1.0, param2=speed, param3=-1.0)
    for lat, lon, vol, depth, tmax, rad in sample_items:
        # the sample point as a waypoint (every GCS shows it on its map), then the dip there
        add(Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=transit)
        add(Cmd.SAMPLE, Frame.MISSION, param1=vol, param2=depth, param3=tmax, param4=rad)
    if ret == "rtl":
        add(Cmd.NAV_RETURN_TO_LAUNCH, Frame.MISSION)
    else:
        add(Cmd.NAV_WAYPOINT, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=transit)
        add(Cmd.NAV_LAND, Frame.GLOBAL_RELATIVE_ALT, x=hlat, y=hlon, z=0.0)
    plan.items = it
    return plan




def _list_of_maps(v: _V, raw, path: str) -> list[dict]:
    if raw is None:
        return []
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        v.err(path, "expected a list of mappings")
        return []
    return raw


def _position(v: _V, d: dict, path: str, frame: LocalFrame, halt: float):
    """(lat, lon) of a mapping with lat/lon or east_m/north_m (offsets from home), or None (said)."""
    has_ll, has_en = "lat" in d or "lon" in d, "east_m" in d or "north_m" in d
    if has_ll == has_en:
        v.err(path, "give lat/lon or east_m/north_m (offsets from home)")
        return None
    if has_ll:
        lat, lon = v.num(d, "lat", path, LAT, required=True), v.num(d, "lon", path, LON, required=True)
        return None if lat is None or lon is None else (lat, lon)
    e, n = v.num(d, "east_m", path, F_OFFSET, default=0.0), v.num(d, "north_m", path, F_OFFSET, default=0.0)
    if e is None or n is None:
        return None
    lat, lon, _ = frame.to_geodetic(e, n, 0.0)
    return round(lat, 7), round(lon, 7)


def _exclusion(v: _V, d: dict, path: str, frame: LocalFrame, halt: float) -> list[Zone]:
    """One ``fence.exclude`` entry: ``{polygon: [[lat, lon], ...]}`` or a circle (lat/lon or
    east_m/north_m, radius_m)."""
    v.keys(d, ZONE_KEYS, path)
    if "polygon" in d:
        poly = _latlon_list(v, d["polygon"], f"{path}.polygon")
        return [Zone(False, tuple(poly))] if poly else []
    at = _position(v, d, path, frame, halt)
    r = v.num(d, "radius_m", path, F_ZONE_R, required=True)
    return [Zone(False, centre=at, radius_m=r, circle=True)] if at is not None and r is not None else []


def _rally_point(v: _V, d: dict, path: str, frame: LocalFrame, halt: float, transit) -> RallyPoint:
    v.keys(d, RALLY_KEYS, path)
    at = _position(v, d, path, frame, halt) or (0.0, 0.0)
    alt = v.num(d, "alt_m", path, F_RALLY_ALT, default=transit if transit is not None else F_RALLY_ALT.default)
    return RallyPoint(at[0], at[1], alt if alt is not None else 0.0)


def pond_zone(waters, frame: LocalFrame, margin: float) -> Zone:
    """The inclusion zone of a pond fence: the outline of the water body nearest home (``waters`` in
    ``frame``, whose origin is home) grown by ``margin`` m of shore, in lat/lon. ValueError (why) without
    water or if the grown outline folds."""
    if not waters:
        raise ValueError("the site has no water body to fence")
    w = min(waters, key=lambda w: 0.0 if w.contains(0.0, 0.0) else w.distance_to_shore(0.0, 0.0))
    pts = grown(w.polygon, margin)
    why = polygon_problem(pts)
    if why:
        raise ValueError(f"{w.name}'s outline grown by {margin:g} m is no simple polygon ({why}): use a smaller "
                         f"margin or draw the fence")
    return Zone(True, tuple(tuple(round(c, 7) for c in frame.to_geodetic(x, y, 0.0)[:2]) for x, y in pts))


def _check_fence(v: _V, fence: GeoFence, frame: LocalFrame, halt: float):
    """The plan's fence as the vehicle would check its upload (:func:`mission.geofence.fence_problems`),
    and home inside it; its zones in the plan's frame (None: no zones, or problems said)."""
    if not fence.zones:
        return None
    to_en = (lambda la, lo: frame.to_enu(la, lo, halt)[:2])
    problems = fence_problems(fence, to_en)
    for _, why in problems:
        v.err("fence", why)
    if problems:
        return None
    local = local_zones(fence, to_en)
    zone = breach_at(local, (0.0, 0.0), (0.0, 0.0), LOAD_HANG_M)
    if zone is not None:
        v.err("fence", f"home is {'outside' if zone.inclusion else 'inside'} the {zone.describe()} (the vehicle "
                       f"could not arm: the canister reaches {LOAD_HANG_M:g} m)")
        return None
    return local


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
    site = site or DEFAULT_SITE
    prm = _default_params()
    prm.update(params or {})
    errs = validate_items(items, params)
    waters = site.water_bodies()
    frame = site.frame
    fn = max_fill_ml or default_max_fill
    liftable = float(fn(battery_v))
    for it in items[1:]:
        if int(it.command) != Cmd.SAMPLE:
            continue
        at = sample_anchor(list(items), it.seq)
        if at is None:
            continue  # validate_items has said so
        e, n, _ = frame.to_enu(at.x, at.y, frame.alt0)
        if not any(w.contains(e, n) for w in waters):
            errs.append(f"item {it.seq} (SAMPLE): sample point ({e:.1f} m east, {n:.1f} m north of the site's "
                        f"home) is not over water")
        vol = it.param1 if it.param1 > 0 else prm["SAMPLE_VOLUME"]
        if liftable is not None:
            limit = liftable * (1.0 - _param_def("SAMPLE_LIFT_MARG").si(prm["SAMPLE_LIFT_MARG"]))
            if vol > limit:
                errs.append(f"item {it.seq} (SAMPLE) param1: {vol:g} mL exceeds the {limit:.0f} mL the vehicle "
                            f"can lift at {battery_v:g} V")
    return errs
