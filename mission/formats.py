"""Mission files: QGC WPL 110 (``.waypoints``, MAVProxy ``wp load``/``wp save``) and QGC ``.plan`` JSON.

Both carry the same :class:`~mission.items.MissionItem` list with ArduPilot numbering (item 0 = home).

*WPL 110* is what MAVProxy and QGroundControl write: the line ``QGC WPL 110``, then one line per item
with 12 tab-separated columns ``seq current frame command p1 p2 p3 p4 x(lat) y(lon) z(alt) autocontinue``.
Numbers are written like MAVProxy (``%f``) unless that would lose precision, in which case the shortest
exact decimal is written, so that a round trip is lossless.

*.plan* is QGroundControl's JSON (``fileType: Plan``): home in ``mission.plannedHomePosition``, the
other items as ``SimpleItem`` s with 7 params (NaN as ``null``), the geofence in ``geoFence`` (QGC's
GeoFenceController: ``polygons`` and ``circles``, each with its ``inclusion`` flag, an optional
``breachReturn`` [lat, lon, alt]) and the rally points in ``rallyPoints`` (``points``: [lat, lon, alt
above home]). A home altitude of ``null`` (PX4 plans, MAVSDK's ``example-mission.plan``) reads as NaN:
item 0 is never flown, so an unknown home altitude is no error. A fence's shapes are read as they are;
whether they make a fence (three vertices, no self-intersection ...) is :mod:`mission.geofence`'s check.

A fence or rally list alone is written as QGC WPL 110 too (:func:`write_items_file`), with its own
items from seq 0: what MAVProxy's ``fence load`` / ``rally load`` read.

In both, every item's params 5/6 are latitude/longitude in degrees (x/y) and param 7 the altitude, as
QGC, MAVSDK and MAVProxy read them; the location-less items (DO_*, RETURN_TO_LAUNCH, SAMPLE) have 0 there.
A file in the pre-0.2 SAMPLE encoding (the sample point in the SAMPLE row's x/y, x 1e7) is converted on
reading (:func:`mission.items.upgrade_legacy_samples`, noted in :attr:`MissionFile.notes`).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Sequence

from mission.fileio import atomic_write_text
from mission.geofence import GeoFence, RallyPoint, Zone, items_kind, numbered
from mission.items import (
    LOCATION_COMMANDS,
    RELATIVE_FRAMES,
    Cmd,
    Frame,
    MissionItem,
    legacy_sample_point,
    upgrade_legacy_samples,
)
from physics.schema import MAX_DEPTH, ConfigError, check_nesting, read_text_file

WPL_HEADER = "QGC WPL 110"


class MissionFormatError(ConfigError):
    """A mission file could not be read; the message names the file and the line or key."""


@dataclass
class MissionFile:
    items: list[MissionItem]
    fence: GeoFence = field(default_factory=GeoFence)
    cruise_speed: float | None = None
    hover_speed: float | None = None
    notes: list[str] = field(default_factory=list)   # what was converted on reading (old SAMPLE encoding)
    ignored: list[str] = field(default_factory=list)  # what the file holds that is not read
    rally: list[RallyPoint] = field(default_factory=list)


# -- WPL ---------------------------------------------------------------------------------------------
def _fmt(v: float) -> str:
    v = float(v)
    if math.isnan(v):
        return "nan"
    s = "%f" % v
    if float(s) == v:
        return s
    return format(Decimal(repr(v)), "f")


def write_wpl(items: Sequence[MissionItem]) -> str:
    lines = [WPL_HEADER]
    for it in items:
        x, y = it.x, it.y
        lines.append("\t".join([
            "%u" % it.seq, "%u" % int(bool(it.current)), "%u" % int(it.frame), "%u" % int(it.command),
            _fmt(it.param1), _fmt(it.param2), _fmt(it.param3), _fmt(it.param4),
            _fmt(x), _fmt(y), _fmt(it.z), "%u" % int(bool(it.autocontinue))]))
    return "\n".join(lines) + "\n"


def read_wpl(text: str, source: str = "<wpl>") -> list[MissionItem]:
    """The items of a WPL 110 text (a file in the old SAMPLE encoding is converted, see
    :func:`mission.items.upgrade_legacy_samples`)."""
    return _read_wpl(text, source)[0]


def _legacy_xy(cmd: int, x: float, y: float) -> tuple[float, float]:
    """x/y of a file row as degrees: a SAMPLE row's are the old encoding's lat/lon x 1e7."""
    return legacy_sample_point(x, y) if cmd == Cmd.SAMPLE else (x, y)


def _read_wpl(text: str, source: str) -> tuple[list[MissionItem], list[str]]:
    lines = text.splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        first = lines[0].strip() if lines else ""
        if first.startswith("QGC WPL"):
            raise MissionFormatError(f"{source}: line 1: WPL version {first[7:].strip()[:10]!r} is not supported "
                                     f"(only {WPL_HEADER!r})")
        raise MissionFormatError(f"{source}: line 1: expected {WPL_HEADER!r}, found {first[:40]!r}")
    items: list[MissionItem] = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        a = line.split()
        if len(a) != 12:
            raise MissionFormatError(f"{source}: line {n}: {len(a)} columns, a WPL 110 row has 12")
        try:
            seq, cur, frame, cmd = (int(a[0]), int(a[1]), int(a[2]), int(a[3]))
            p = [float(v) for v in a[4:11]]
            auto = int(float(a[11]))
        except ValueError as e:
            raise MissionFormatError(f"{source}: line {n}: {e}") from None
        bad = next((k for k, v in enumerate(p) if not math.isfinite(v)), None)
        if bad is not None:
            raise MissionFormatError(f"{source}: line {n}: column {bad + 5} = {a[4 + bad]!r} is not a finite number")
        if seq == 0 and cmd == 0:
            cmd = int(Cmd.NAV_WAYPOINT)  # Mission Planner writes home as command 0
        x, y = _legacy_xy(cmd, p[4], p[5])
        items.append(MissionItem(seq, cmd, frame, p[0], p[1], p[2], p[3], x, y, p[6],
                                 autocontinue=bool(auto), current=bool(cur)))
    for i, it in enumerate(items):
        if it.seq != i:
            raise MissionFormatError(f"{source}: row {i + 1} has seq {it.seq}, expected {i}")
    if not items:
        raise MissionFormatError(f"{source}: no items, not even home (row 0)")
    return upgrade_legacy_samples(items)


# -- .plan -------------------------------------------------------------------------------------------
def _num_or_null(v: float):
    v = float(v)
    return None if math.isnan(v) else (int(v) if v.is_integer() and abs(v) < 2 ** 53 else v)


def write_plan(items: Sequence[MissionItem], fence: GeoFence | None = None, cruise_speed: float = 3.0,
               hover_speed: float = 3.0, rally: Sequence[RallyPoint] = ()) -> str:
    if not items:
        raise ValueError("a .plan needs at least the home item")
    home = items[0]
    out_items = []
    for it in items[1:]:
        d = {
            "autoContinue": bool(it.autocontinue),
            "command": int(it.command),
            "doJumpId": it.seq,
            "frame": int(it.frame),
            "params": [_num_or_null(v) for v in (it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z)],
            "type": "SimpleItem",
        }
        if int(it.command) in LOCATION_COMMANDS:   # as QGC: the altitude keys for items with a coordinate
            d["AMSLAltAboveTerrain"] = None
            d["Altitude"] = _num_or_null(it.z)
            d["AltitudeMode"] = 1 if int(it.frame) in RELATIVE_FRAMES else 2
        out_items.append(dict(sorted(d.items())))
    fence = fence or GeoFence()
    if any(z.centre is None for z in fence.circles):
        raise ValueError("a .plan has no circle around home: give the circle a centre")
    doc = {
        "fileType": "Plan",
        "geoFence": {
            "circles": [{"circle": {"center": list(z.centre), "radius": z.radius_m}, "inclusion": z.inclusion,
                         "version": 1} for z in fence.circles],
            "polygons": [{"inclusion": z.inclusion, "polygon": [[la, lo] for la, lo in z.vertices], "version": 1}
                         for z in fence.polygons],
            "version": 2,
        },
        "groundStation": "slung-sitl",
        "mission": {
            "cruiseSpeed": cruise_speed,
            "firmwareType": 3,          # MAV_AUTOPILOT_ARDUPILOTMEGA
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": hover_speed,
            "items": out_items,
            "plannedHomePosition": [_num_or_null(v) for v in (home.x, home.y, home.z)],
            "vehicleType": 2,           # MAV_TYPE_QUADROTOR
            "version": 2,
        },
        "rallyPoints": {"points": [[p.lat, p.lon, p.alt_m] for p in rally], "version": 2},
        "version": 1,
    }
    if fence.return_point is not None:
        doc["geoFence"]["breachReturn"] = list(fence.return_point)
    if fence.alt_max_m is not None:
        doc["geoFence"]["slungSitlAltMax"] = fence.alt_max_m  # QGC keeps the altitude in FENCE_ALT_MAX
    return json.dumps(doc, indent=4) + "\n"


def _f(v, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MissionFormatError(f"{where}: {v!r} is not a number")
    return float(v)


PLAN_VERSION = 1          # the .plan file's "version" QGroundControl writes and reads
PLAN_MISSION_VERSION = 2  # its "mission": {"version": 2}


def read_plan(text: str, source: str = "<plan>") -> MissionFile:
    check_nesting(text, source)
    try:
        doc = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as e:
        raise MissionFormatError(f"{source}: line {e.lineno} column {e.colno}: invalid JSON ({e.msg})") from None
    except RecursionError:
        raise MissionFormatError(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    except MissionFormatError as e:   # NaN / Infinity
        raise MissionFormatError(f"{source}: {e}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFormatError(f"{source}: not a QGroundControl plan (fileType must be 'Plan')")
    if doc.get("version", PLAN_VERSION) != PLAN_VERSION:
        raise MissionFormatError(f"{source}: version {doc.get('version')!r} is not supported "
                                 f"(QGroundControl .plan version {PLAN_VERSION})")
    m = doc.get("mission")
    if not isinstance(m, dict):
        raise MissionFormatError(f"{source}: mission: missing")
    if m.get("version", PLAN_MISSION_VERSION) != PLAN_MISSION_VERSION:
        raise MissionFormatError(f"{source}: mission.version {m.get('version')!r} is not supported "
                                 f"(version {PLAN_MISSION_VERSION})")
    hp = m.get("plannedHomePosition")
    if not (isinstance(hp, list) and len(hp) == 3):
        raise MissionFormatError(f"{source}: mission.plannedHomePosition: expected [lat, lon, alt]")
    # lat/lon finite; a null altitude (PX4 plans) reads as NaN: item 0 is never flown
    hp = [_finite(v, f"{source}: mission.plannedHomePosition[{k}]") for k, v in enumerate(hp[:2])] + \
        [math.nan if hp[2] is None else _finite(hp[2], f"{source}: mission.plannedHomePosition[2]")]
    items = [MissionItem(0, int(Cmd.NAV_WAYPOINT), int(Frame.GLOBAL), x=hp[0], y=hp[1], z=hp[2])]
    raw = m.get("items", [])
    if not isinstance(raw, list):
        raise MissionFormatError(f"{source}: mission.items: expected a list")
    for i, d in enumerate(raw):
        where = f"{source}: mission.items[{i}]"
        if not isinstance(d, dict):
            raise MissionFormatError(f"{where}: expected an object")
        if d.get("type") != "SimpleItem":
            raise MissionFormatError(f"{where}: type {d.get('type')!r} (survey/structure scan etc.) is not "
                                     f"supported; only SimpleItem")
        params = d.get("params")
        if not (isinstance(params, list) and len(params) == 7):
            raise MissionFormatError(f"{where}.params: expected 7 values")
        try:
            cmd, frame = int(d["command"]), int(d["frame"])
        except (KeyError, TypeError, ValueError):
            raise MissionFormatError(f"{where}: command and frame must be integers") from None
        p = [_f(v, f"{where}.params[{k}]") for k, v in enumerate(params)]
        x, y = _legacy_xy(cmd, p[4], p[5])
        items.append(MissionItem(len(items), cmd, frame, p[0], p[1], p[2], p[3], x, y, p[6],
                                 autocontinue=bool(d.get("autoContinue", True))))
    cs, hs = m.get("cruiseSpeed"), m.get("hoverSpeed")
    items, notes = upgrade_legacy_samples(items)
    return MissionFile(items, _read_geofence(doc, source),
                       None if cs is None else _finite(cs, f"{source}: mission.cruiseSpeed"),
                       None if hs is None else _finite(hs, f"{source}: mission.hoverSpeed"), notes,
                       rally=_read_rally(doc, source))


def _latlon(v, where: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) in (2, 3)):
        raise MissionFormatError(f"{where}: expected [lat, lon], got {v!r}")
    la, lo = _finite(v[0], f"{where}[0]"), _finite(v[1], f"{where}[1]")
    if not (-90 <= la <= 90 and -180 <= lo <= 180):
        raise MissionFormatError(f"{where}: ({la:g}, {lo:g}) is not a latitude/longitude")
    return la, lo


def _read_geofence(doc: dict, source: str) -> GeoFence:
    """QGC's geoFence: polygons and circles with their inclusion flags, the breach return point, and
    this project's ceiling (``slungSitlAltMax``)."""
    gf = doc.get("geoFence") or {}
    if not isinstance(gf, dict):
        raise MissionFormatError(f"{source}: geoFence: expected an object")
    zones: list[Zone] = []
    for k, pg in enumerate(_list(gf.get("polygons"), f"{source}: geoFence.polygons")):
        where = f"{source}: geoFence.polygons[{k}]"
        if not isinstance(pg, dict):
            raise MissionFormatError(f"{where}: expected an object")
        raw = _list(pg.get("polygon"), f"{where}.polygon")
        pts = tuple(_latlon(v, f"{where}.polygon[{j}]") for j, v in enumerate(raw))
        zones.append(Zone(bool(pg.get("inclusion", True)), pts))
    for k, c in enumerate(_list(gf.get("circles"), f"{source}: geoFence.circles")):
        where = f"{source}: geoFence.circles[{k}]"
        cc = c.get("circle") if isinstance(c, dict) else None
        if not isinstance(cc, dict):
            raise MissionFormatError(f"{where}: expected {{\"circle\": {{\"center\": [lat, lon], \"radius\": m}}}}")
        r = _finite(cc.get("radius"), f"{where}.circle.radius")
        zones.append(Zone(bool(c.get("inclusion", True)), centre=_latlon(cc.get("center"), f"{where}.circle.center"),
                          radius_m=r, circle=True))
    ret = gf.get("breachReturn")
    if ret is not None:
        la, lo = _latlon(ret, f"{source}: geoFence.breachReturn")
        ret = (la, lo, _finite(ret[2], f"{source}: geoFence.breachReturn[2]") if len(ret) == 3 else 0.0)
    alt = gf.get("slungSitlAltMax")
    return GeoFence(numbered(zones), ret, None if alt is None else _finite(alt, "geoFence.slungSitlAltMax"))


def _read_rally(doc: dict, source: str) -> list[RallyPoint]:
    """QGC's rallyPoints (version 2): [lat, lon, alt above home] each."""
    rp = doc.get("rallyPoints")
    if rp is None:
        return []
    if not isinstance(rp, dict):
        raise MissionFormatError(f"{source}: rallyPoints: expected an object")
    out = []
    for k, pt in enumerate(_list(rp.get("points"), f"{source}: rallyPoints.points")):
        where = f"{source}: rallyPoints.points[{k}]"
        if not (isinstance(pt, list) and len(pt) == 3):
            raise MissionFormatError(f"{where}: expected [lat, lon, alt], got {pt!r}")
        la, lo = _latlon(pt, where)
        out.append(RallyPoint(la, lo, _finite(pt[2], f"{where}[2]"), k))
    return out


def _no_constant(name: str):
    """json.loads accepts NaN/Infinity, which are not JSON (QGroundControl writes null)."""
    raise MissionFormatError(f"{name} is not a JSON value (use null for an unused parameter)")


def _list(v, where: str) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise MissionFormatError(f"{where}: expected a list, got {type(v).__name__}")
    return v


def _finite(v, where: str) -> float:
    """A finite number, or :class:`MissionFormatError` naming ``where``."""
    x = _f(v, where)
    if not math.isfinite(x):
        raise MissionFormatError(f"{where}: {v!r} is not a finite number")
    return x


# -- files ---------------------------------------------------------------------------------------
def sniff(text: str) -> str:
    """"wpl" | "plan" | "yaml" from the content."""
    head = text.lstrip()
    if head.startswith("QGC WPL"):   # any version: read_wpl names the unsupported ones
        return "wpl"
    if head.startswith("{"):
        return "plan"
    return "yaml"


def read_mission_file(path: str | Path) -> MissionFile:
    """Read a ``.waypoints`` or ``.plan`` file (by content). Raises :class:`MissionFormatError`."""
    path = Path(path)
    try:
        text = read_text_file(path)
    except ConfigError as e:
        raise MissionFormatError(str(e)) from None
    kind = sniff(text)
    if kind == "wpl":
        items, notes = _read_wpl(text, str(path))
        what = items_kind(items)
        if what != "mission":
            raise MissionFormatError(f"{path}: a {what} file (only {'fence' if what == 'fence' else 'rally point'} "
                                     f"items, as MAVProxy's `{what} save` writes), not a mission: give it to "
                                     f"`slung-sitl plan MISSION --{what} {path}` or load it with MAVProxy's "
                                     f"`{what} load`")
        return MissionFile(items, notes=notes)
    if kind == "plan":
        return read_plan(text, str(path))
    raise MissionFormatError(f"{path}: neither a QGC WPL 110 file nor a .plan")


def write_mission_file(path: str | Path, items: Sequence[MissionItem], fence: GeoFence | None = None,
                       speed: float = 3.0, rally: Sequence[RallyPoint] = ()) -> str:
    """Write by extension: ``.plan`` = QGC JSON (mission, fence, rally points), anything else
    (``.waypoints``, ``.txt``) = WPL 110 (the mission). Atomic. Returns the format written ("plan" | "wpl")."""

    path = Path(path)
    if path.suffix.lower() == ".plan":
        atomic_write_text(path, write_plan(items, fence, cruise_speed=speed, hover_speed=speed, rally=rally))
        return "plan"
    atomic_write_text(path, write_wpl(items))
    return "wpl"


def write_items_file(path: str | Path, items: Sequence[MissionItem]) -> None:
    """A fence's or rally points' items as QGC WPL 110 (seq from 0, no home row): the files MAVProxy's
    ``fence load`` and ``rally load`` read. Atomic."""
    atomic_write_text(Path(path), write_wpl([it.with_seq(i) for i, it in enumerate(items)]))
