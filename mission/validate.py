"""Upload-time validation of a mission (MISSION_COUNT ... MISSION_ACK).

Anything the vehicle would not execute as written is refused *before* it replaces the stored mission,
never skipped in flight. Each problem is an :class:`ItemError` naming the item (seq and command), the
field and the reason, plus the MAV_MISSION_RESULT name the bridge should answer with
(``mav_result``, a string: this package imports no MAVLink).

Items use ArduPilot numbering: ``items[0]`` is home (seq 0) and is never executed. The home the
relative checks use is the vehicle's when it is given (``home``: ArduPilot ignores the uploaded item 0),
else item 0's lat/lon/alt (AMSL) when they are non-zero; an unknown home altitude (NaN, a PX4 plan's
``null``) is no error.

Altitudes as ArduCopter bounds them: a relative altitude (frame 3) is checked against home (no
waypoint below it, no take-off to or below it, the ceiling); an absolute one (frame 0, AMSL) is stored
as given whatever its height against home, as ArduPilot stores it (only the ceiling above home applies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

from mission import bounds as B
from mission.geofence import ALT_MAX, CIRCLE, fences_enabled_by_param
from mission.params import MISSION_PARAMS
from mission.status import Result
from mission.items import (CONVERT_HINT, LOCATION_COMMANDS, MIN_TRANSIT_ALT_M, NAV_COMMANDS, POSITION_FRAMES,
                           POINT_COMMANDS, RELATIVE_FRAMES, RELAYS, SAMPLE_FRAMES, SERVO_CHANNELS, Cmd,
                           MissionItem, command_name, motor_channel, sample_anchor)
from mission import winch
from mission.nav import YawRequest

SUPPORTED_COMMANDS: frozenset[int] = frozenset(int(c) for c in Cmd)

_PARAM_RESULT = {
    "param1": "MAV_MISSION_INVALID_PARAM1", "param2": "MAV_MISSION_INVALID_PARAM2",
    "param3": "MAV_MISSION_INVALID_PARAM3", "param4": "MAV_MISSION_INVALID_PARAM4",
    "x": "MAV_MISSION_INVALID_PARAM5_X", "y": "MAV_MISSION_INVALID_PARAM6_Y",
    "z": "MAV_MISSION_INVALID_PARAM7", "command": "MAV_MISSION_UNSUPPORTED",
    "frame": "MAV_MISSION_UNSUPPORTED_FRAME", "seq": "MAV_MISSION_INVALID_SEQUENCE",
}


@dataclass(frozen=True)
class ItemError:
    seq: int
    command: int
    field: str   # "command" | "frame" | "param1".."param4" | "x" | "y" | "z" | "seq" | "mission"
    reason: str

    @property
    def mav_result(self) -> str:
        """MAV_MISSION_RESULT enum name for the MISSION_ACK."""
        return _PARAM_RESULT.get(self.field, "MAV_MISSION_INVALID")

    def __str__(self) -> str:
        return f"item {self.seq} ({command_name(self.command)}) {self.field}: {self.reason}"


def _sample_bounds() -> dict[str, tuple[str, float, float, str]]:
    by = {d.name: d for d in MISSION_PARAMS}
    out = {}
    for field, name in (("param1", "SAMPLE_VOLUME"), ("param2", "SAMPLE_DEPTH"),
                        ("param3", "SAMPLE_TIME_MAX"), ("param4", "SAMPLE_RADIUS")):
        d = by[name]
        out[field] = (name, d.min, d.max, d.units)
    return out


def _finite(v: float) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _lat_lon(lat: float, lon: float) -> bool:
    return _finite(lat) and _finite(lon) and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0


def mission_errors(items: Sequence[MissionItem], params: Mapping[str, float] | None = None,
                   liftable_ml: float | None = None, battery_voltage: float | None = None,
                   home: tuple[float, float, float] | None = None) -> list[ItemError]:
    """All problems of ``items`` (empty list = acceptable).

    ``params``: the parameter values (a ParamStore or dict); with ``FENCE_ENABLE`` = 1 the items are
    checked against ``FENCE_ALT_MAX`` and ``FENCE_RADIUS`` around the home item, as far as
    ``FENCE_TYPE`` configures those fences (bits 1 and 2). ``liftable_ml``
    (optional): the fill the vehicle can lift now (at ``battery_voltage``); SAMPLE volumes above it are
    refused. ``home``: the vehicle's (lat, lon, alt AMSL); None: item 0's.
    """
    params = params if params is not None else {}
    errs: list[ItemError] = []
    n = len(items)
    if home is not None:
        home = MissionItem(0, int(Cmd.NAV_WAYPOINT), 0, x=float(home[0]), y=float(home[1]), z=float(home[2]))
    else:
        home = items[0] if n else None
    home_known = home is not None and (home.x != 0.0 or home.y != 0.0)
    home_alt_known = home_known and _finite(home.z)
    fences = fences_enabled_by_param(params)
    fence_alt = float(params.get("FENCE_ALT_MAX", 60.0))
    fence_r = float(params.get("FENCE_RADIUS", 300.0))
    bounds = _sample_bounds()

    def err(it: MissionItem, field: str, reason: str) -> None:
        errs.append(ItemError(it.seq, int(it.command), field, reason))

    if n > B.MISSION_CAPACITY:
        err(items[0], "mission", f"{n} items (home included) exceed the vehicle's capacity of "
                                 f"{B.MISSION_CAPACITY}")
        return errs
    for i, it in enumerate(items):
        if it.seq != i:
            err(it, "seq", f"sequence number {it.seq} at position {i}")
            continue
        if i == 0:  # home: stored, never executed; a NaN altitude is unknown, a NaN or absurd position no home
            for f, lo, hi in (("x", -90.0, 90.0), ("y", -180.0, 180.0), ("z", -1e5, 1e5)):
                v = getattr(it, f)
                if not (_finite(v) and lo <= v <= hi) and not (f == "z" and isinstance(v, float) and math.isnan(v)):
                    err(it, f, f"home {f} = {v!r} is not a finite value in [{lo:g}, {hi:g}]")
            continue
        if it.mission_type != 0:
            err(it, "mission", f"mission_type {it.mission_type} item in a mission (fence/rally go separately)")
            continue
        cmd = int(it.command)
        if cmd not in SUPPORTED_COMMANDS:
            err(it, "command", f"{command_name(cmd)} is not supported by this vehicle")
            continue
        for f in ("param1", "param2", "param3", "param4", "x", "y", "z"):
            v = getattr(it, f)
            if isinstance(v, float) and math.isinf(v):
                err(it, f, "is infinite")
        if cmd in LOCATION_COMMANDS:
            if int(it.frame) not in POSITION_FRAMES:
                err(it, "frame", f"frame {int(it.frame)} is not supported (use 3 GLOBAL_RELATIVE_ALT or 0 GLOBAL)")
                continue
            if not (_finite(it.x) and -90.0 <= it.x <= 90.0):
                err(it, "x", f"latitude {it.x} outside [-90, 90]")
            if not (_finite(it.y) and -180.0 <= it.y <= 180.0):
                err(it, "y", f"longitude {it.y} outside [-180, 180]")
            if not _finite(it.z):
                err(it, "z", "altitude is not a number")
                continue
            relative = int(it.frame) in RELATIVE_FRAMES
            rel = it.z if relative else (it.z - home.z if home_alt_known else None)
            if relative and cmd == Cmd.NAV_TAKEOFF and rel <= 0.0:
                err(it, "z", f"take-off altitude {rel:g} m above home must be > 0")
            if relative and cmd in (Cmd.NAV_WAYPOINT, Cmd.NAV_LOITER_TIME, Cmd.NAV_LOITER_UNLIM) and rel < 0.0:
                err(it, "z", f"altitude {rel:g} m is below home")
            if fences & ALT_MAX and rel is not None and rel > fence_alt:
                err(it, "z", f"altitude {rel:g} m above home exceeds FENCE_ALT_MAX {fence_alt:g} m")
            elif rel is not None and (relative or rel > 0.0) and B.altitude_problem(rel, None):
                err(it, "z", B.altitude_problem(rel, None))
            if home_known and (it.x != 0.0 or it.y != 0.0) and _lat_lon(it.x, it.y) and _lat_lon(home.x, home.y):
                d = _ground_distance(home.x, home.y, it.x, it.y)
                if d > B.MAX_RANGE_M:
                    err(it, "x", f"position {d / 1000:.1f} km from home exceeds {B.MAX_RANGE_M / 1000:g} km")
            if fences & CIRCLE and home_known and (it.x != 0.0 or it.y != 0.0) and _lat_lon(it.x, it.y) \
                    and _lat_lon(home.x, home.y):
                d = _ground_distance(home.x, home.y, it.x, it.y)
                if d > fence_r:
                    err(it, "x", f"position {d:.0f} m from home is outside FENCE_RADIUS {fence_r:g} m")
        if cmd == Cmd.NAV_WAYPOINT:
            if not (_finite(it.param1) and 0.0 <= it.param1 <= 3600.0):
                err(it, "param1", f"hold time {it.param1} s outside [0, 3600]")
            if not (_finite(it.param2) and 0.0 <= it.param2 <= 100.0):
                err(it, "param2", f"acceptance radius {it.param2} m outside [0, 100]")
        elif cmd == Cmd.NAV_LOITER_TIME:
            if not (_finite(it.param1) and 0.0 <= it.param1 <= 86400.0):
                err(it, "param1", f"loiter time {it.param1} s outside [0, 86400]")
        elif cmd == Cmd.NAV_DELAY:
            if _finite(it.param1) and it.param1 < 0:
                err(it, "param1", "time-of-day delays (param1 = -1) need a UTC clock; give seconds in param1")
            elif not (_finite(it.param1) and it.param1 <= 86400.0):
                err(it, "param1", f"delay {it.param1} s outside [0, 86400]")
        elif cmd == Cmd.CONDITION_DELAY:
            if not (_finite(it.param1) and 0.0 <= it.param1 <= 86400.0):
                err(it, "param1", f"delay {it.param1} s outside [0, 86400]")
        elif cmd == Cmd.DO_CHANGE_SPEED:
            if not (_finite(it.param1) and int(it.param1) == it.param1 and 0 <= it.param1 <= 3):
                err(it, "param1", f"speed type {it.param1} must be 0 (air), 1 (ground), 2 (climb) or 3 (descent)")
            if not (_finite(it.param2) and (0.0 < it.param2 <= 20.0 or it.param2 in (-1.0, -2.0))):
                err(it, "param2", f"speed {it.param2} m/s must be in (0, 20], -1 (no change) or -2 (default)")
        elif cmd == Cmd.DO_JUMP:
            tgt, count = it.param1, it.param2
            if not (_finite(tgt) and int(tgt) == tgt and 1 <= tgt < n):
                err(it, "param1", f"jump target {tgt} is not an item of this mission (1..{n - 1})")
            elif int(tgt) == i:
                err(it, "param1", "jumps to itself")
            elif not (_finite(count) and int(count) == count and count >= -1):
                err(it, "param2", f"repeat count {count} must be an integer >= -1 (-1 = forever)")
            else:
                lo, hi = sorted((int(tgt), i))
                body = [items[k] for k in range(lo, hi + (0 if int(tgt) < i else 1))]
                if int(tgt) < i and not any(int(b.command) in NAV_COMMANDS for b in body):
                    err(it, "param1", f"loop {int(tgt)}..{i} contains no navigation item")
        elif cmd == Cmd.DO_WINCH:
            _winch_errors(it, err, int(params.get("WINCH_TYPE", 0)))
        elif cmd in _DO_CHECKS:
            _DO_CHECKS[cmd](it, err)
        elif cmd == Cmd.SAMPLE:
            _sample_errors(items, it, home, home_known, err)
            for field, (pname, lo, hi, units) in bounds.items():
                v = getattr(it, field)
                if not _finite(v) or (v != 0.0 and not (lo <= v <= hi)):
                    err(it, field, f"{v} {units} outside [{lo:g}, {hi:g}] (0 = {pname})")
            vol = it.param1 if it.param1 > 0 else float(params.get("SAMPLE_VOLUME", 250.0))
            if liftable_ml is not None and _finite(liftable_ml) and vol > liftable_ml:
                at = f" at {battery_voltage:.1f} V" if battery_voltage is not None else ""
                err(it, "param1", f"volume {vol:g} mL exceeds the {liftable_ml:.0f} mL the vehicle can lift{at}")
    return errs


def _whole(v: float, lo: float, hi: float) -> bool:
    return _finite(v) and float(v).is_integer() and lo <= v <= hi


def _servo_errors(it: MissionItem, err, repeat: bool) -> None:
    """DO_SET_SERVO / DO_REPEAT_SERVO: a channel the vehicle drives (1..16; 1..4 are its motors, which
    ArduCopter refuses in flight: "Channel N is already in use"), a PWM, a count and a cycle time."""
    ch, pwm = it.param1, it.param2
    if not _whole(ch, 1, SERVO_CHANNELS):
        err(it, "param1", f"servo channel {ch:g} is not a whole number in 1..{SERVO_CHANNELS}")
    elif motor_channel(int(ch)):
        err(it, "param1", f"servo channel {int(ch)} is motor {int(ch)} (already in use): use 5..{SERVO_CHANNELS}")
    if not _whole(pwm, 0, 3000):
        err(it, "param2", f"PWM {pwm:g} us is not a whole number in 0..3000")
    if repeat:
        if not _whole(it.param3, 0, 65535):
            err(it, "param3", f"repeat count {it.param3:g} is not a whole number in 0..65535")
        if not (_finite(it.param4) and 0.0 < it.param4 <= 3600.0):
            err(it, "param4", f"cycle time {it.param4:g} s outside (0, 3600]")


def _relay_errors(it: MissionItem, err, repeat: bool) -> None:
    """DO_SET_RELAY / DO_REPEAT_RELAY: relay 0..RELAYS-1 (ArduPilot numbers them from 0 here), on/off
    (anything else toggles), a count and a cycle time."""
    if not _whole(it.param1, 0, RELAYS - 1):
        err(it, "param1", f"relay {it.param1:g} is not a whole number in 0..{RELAYS - 1}")
    if repeat:
        if not _whole(it.param2, 0, 65535):
            err(it, "param2", f"repeat count {it.param2:g} is not a whole number in 0..65535")
        if not (_finite(it.param3) and 0.0 < it.param3 <= 3600.0):
            err(it, "param3", f"cycle time {it.param3:g} s outside (0, 3600]")
    elif not _finite(it.param2):
        err(it, "param2", "relay state is not a number")


def _point_errors(it: MissionItem, err) -> None:
    """A DO item's location (ROI, landing start): a latitude/longitude, or 0, 0 for none."""
    if it.x == 0.0 and it.y == 0.0:
        return
    if int(it.frame) not in POSITION_FRAMES:
        err(it, "frame", f"frame {int(it.frame)} is not supported (use 3 GLOBAL_RELATIVE_ALT or 0 GLOBAL)")
    elif not _lat_lon(it.x, it.y):
        err(it, "x", f"position {it.x!r}, {it.y!r} is not a latitude/longitude (0, 0: none)")


def _yaw_errors(it: MissionItem, err) -> None:
    r = YawRequest.from_condition_yaw(it.param1, it.param2, it.param3, it.param4)
    if isinstance(r, str):
        why = r.removeprefix("CONDITION_YAW: ")
        first = why.split()[0]
        field = {"angle": "param1", "rate": "param2", "direction": "param3"}.get(first, "param4")
        err(it, field, why)


def _fence_enable_errors(it: MissionItem, err) -> None:
    if not (_finite(it.param1) and it.param1 in (0.0, 1.0, 2.0)):
        err(it, "param1", f"{it.param1:g} must be 0 (disable), 1 (enable) or 2 (disable the floor)")
    elif not (_finite(it.param2) and it.param2 == int(it.param2) and 0 <= it.param2 <= 15):
        err(it, "param2", f"fences {it.param2:g} must be a FENCE_TYPE mask 0..15 (0: all)")


def _gripper_errors(it: MissionItem, err) -> None:
    if not (_finite(it.param2) and it.param2 in (0.0, 1.0)):
        err(it, "param2", f"gripper action {it.param2:g} must be 0 (release) or 1 (grab)")


def _winch_errors(it: MissionItem, err, winch_type: int) -> None:
    """DO_WINCH: a winch to drive (WINCH_TYPE, which only a configured drum allows) and ArduCopter's
    reading of params 1-4 (:func:`mission.winch.parse`); what the drum can reach is judged when it runs."""
    if winch_type == 0:
        err(it, "command", "no winch (WINCH_TYPE 0): DO_WINCH cannot be flown")
        return
    r = winch.parse(it.param1, it.param2, it.param3, it.param4)
    if isinstance(r, str):
        field = {"instance": "param1", "action": "param2", "length": "param3"}.get(r.split()[1], "param4")
        err(it, field, r.removeprefix("DO_WINCH: "))


#: Upload checks of the DO items that act on the vehicle (``DoAction`` s) and of the point items.
_DO_CHECKS: dict[int, Callable] = {
    Cmd.CONDITION_YAW: _yaw_errors,
    Cmd.DO_SET_SERVO: lambda it, err: _servo_errors(it, err, False),
    Cmd.DO_REPEAT_SERVO: lambda it, err: _servo_errors(it, err, True),
    Cmd.DO_SET_RELAY: lambda it, err: _relay_errors(it, err, False),
    Cmd.DO_REPEAT_RELAY: lambda it, err: _relay_errors(it, err, True),
    Cmd.DO_GRIPPER: _gripper_errors,
    Cmd.DO_FENCE_ENABLE: _fence_enable_errors,
    **{c: _point_errors for c in POINT_COMMANDS},
}


def _sample_errors(items, it: MissionItem, home, home_known: bool, err) -> None:
    """A SAMPLE has no position of its own: x = y = 0, and a NAV_WAYPOINT (or LOITER) with a position
    before it at a transit altitude the hanging canister clears the water from."""
    if int(it.frame) not in SAMPLE_FRAMES:
        err(it, "frame", f"frame {int(it.frame)} is not supported (a SAMPLE has no position: use 2 MISSION)")
        return
    for f in ("x", "y"):
        v = getattr(it, f)
        if v != 0.0:
            err(it, f, f"{v:g}: a SAMPLE has no position of its own (params 5/6 must be 0); it dips at the "
                       f"NAV_WAYPOINT before it. A file that keeps the sample point here (the old encoding): "
                       f"{CONVERT_HINT}")
            return
    at = sample_anchor(list(items), it.seq)
    if at is None:
        err(it, "mission", "no NAV_WAYPOINT with a position before it: a SAMPLE dips at the position of the "
                           "waypoint (or LOITER) just before it")
        return
    rel = at.z if int(at.frame) in RELATIVE_FRAMES else (at.z - home.z if home_known else None)
    if rel is not None and _finite(rel) and rel < MIN_TRANSIT_ALT_M:
        errs_item = MissionItem(at.seq, int(at.command), at.frame)
        err(errs_item, "z", f"altitude {rel:g} m above home is below the {MIN_TRANSIT_ALT_M:g} m transit altitude "
                            f"the SAMPLE at item {it.seq} needs (the canister hangs 0.35 m below the quad + 1 m "
                            f"clearance)")


def validate_items(items: Sequence[MissionItem], params: Mapping[str, float] | None = None,
                   liftable_ml: float | None = None, battery_voltage: float | None = None) -> list[str]:
    """The problems of :func:`mission_errors` as messages ("item 3 (DO_SET_SERVO) command: ...")."""
    return [str(e) for e in mission_errors(items, params, liftable_ml, battery_voltage)]


def check_mission(items: Sequence[MissionItem], params: Mapping[str, float] | None = None,
                  liftable_ml: float | None = None, battery_voltage: float | None = None, *,
                  to_en: Callable | None = None, over_water: Callable | None = None,
                  home: tuple[float, float, float] | None = None,
                  dip_clearance: Callable | None = None):
    """A :class:`mission.status.Result` for ``VehicleAPI.check_mission``: accepted, or refused with the
    first problem as the reason and its MAV_MISSION_RESULT as the code (lower case without the
    ``MAV_MISSION_`` prefix: ``"invalid_param5_x"``, ``"unsupported_frame"``, ``"unsupported"`` ...).
    Given the vehicle's ``to_en(lat, lon) -> (e, n)`` (m east and north of its origin) and ``over_water((e, n)) -> bool``, the
    site's rules too (:func:`site_problem`; ``dip_clearance`` for its shores)."""
    errs = mission_errors(items, params, liftable_ml, battery_voltage, home)
    if not errs:
        if to_en is not None and over_water is not None:
            return site_problem(items, to_en, over_water, dip_clearance)
        return Result.accepted()
    e = errs[0]
    more = f" (+{len(errs) - 1} more)" if len(errs) > 1 else ""
    # the MISSION_ACK names the field: MAV_MISSION_INVALID_PARAM7 for a bad altitude, ...
    return Result(False, str(e) + more, e.mav_result.lower().removeprefix("mav_mission_"))


def site_problem(items: Sequence[MissionItem], to_en: Callable, over_water: Callable,
                 dip_clearance: Callable | None = None) -> Result:
    """The rules of the vehicle's site: every positioned item within the envelope's range of the
    origin (:func:`mission.bounds.range_problem`), every SAMPLE's dip point (the NAV_WAYPOINT before it)
    over water and far enough from the shore that the quad's own frame clears the bank at the dip's
    lowest height (``dip_clearance(e, n)``: m of clearance there, < 0 where it would touch; a propeller
    resting on a kerb snags on the climb). ``to_en(lat, lon) -> (e, n)`` is the local frame's
    conversion, ``over_water((e, n))``."""
    items = list(items)
    for it in items[1:]:
        if int(it.command) in NAV_COMMANDS and int(it.command) not in (Cmd.NAV_DELAY, Cmd.NAV_RETURN_TO_LAUNCH) \
                and int(it.frame) in POSITION_FRAMES and (it.x != 0.0 or it.y != 0.0):
            e, n = to_en(it.x, it.y)
            problem = B.range_problem(e, n)
            if problem:
                return Result(False, f"item {it.seq} ({command_name(int(it.command))}) x: "
                                     f"position {problem}", "invalid_param5_x")
        at = sample_anchor(items, it.seq) if int(it.command) == Cmd.SAMPLE else None
        if at is not None:
            e, n = to_en(at.x, at.y)
            if not over_water((e, n)):
                return Result(False, f"item {at.seq} ({command_name(at.command)}) x: the SAMPLE "
                              f"at item {it.seq} dips here, {e:.1f} m E, {n:.1f} m N of the origin, "
                              f"which is not over water", "invalid_param5_x")
            c = dip_clearance(e, n) if dip_clearance is not None else math.inf
            if c < 0.0:
                return Result(False, f"item {at.seq} ({command_name(at.command)}) x: the SAMPLE "
                              f"at item {it.seq} dips here, {e:.1f} m E, {n:.1f} m N of the origin, "
                              f"so near the shore that the quad's frame would touch the bank ({-c:.2f} m "
                              f"into it at the dip's lowest height, SAMPLE_MIN_RNG)", "invalid_param5_x")
    return Result.accepted()


def _ground_distance(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance, m (haversine; plenty for fence radii)."""
    r = 6371008.8
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(min(1.0, math.sqrt(a)))
