"""Mission files: QGC WPL 110 (``.waypoints``, MAVProxy ``wp load``/``wp save``) and QGC ``.plan`` JSON.

Both carry the same :class:`~mission.items.MissionItem` list with ArduPilot numbering (item 0 = home).

*WPL 110* is what MAVProxy and QGroundControl write: the line ``QGC WPL 110``, then one line per item
with 12 tab-separated columns ``seq current frame command p1 p2 p3 p4 x(lat) y(lon) z(alt) autocontinue``.
Numbers are written like MAVProxy (``%f``) unless that would lose precision, in which case the shortest
exact decimal is written, so that a round trip is lossless.

*.plan* is QGroundControl's JSON (``fileType: Plan``): home in ``mission.plannedHomePosition``, the
other items as ``SimpleItem`` s with 7 params (NaN as ``null``), an optional inclusion geofence
(circles and polygons) in ``geoFence``. A home altitude of ``null`` (PX4 plans, MAVSDK's
``example-mission.plan``) reads as NaN: item 0 is never flown, so an unknown home altitude is no error.
Rally points (``rallyPoints``) are not read: :attr:`MissionFile.ignored` says so, the rest is read.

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


@dataclass(frozen=True)
class Fence:
    """Inclusion geofence: stay below ``alt_max_m`` (above home), inside every circle and polygon."""

    alt_max_m: float | None = None
    circles: tuple[tuple[float, float, float], ...] = ()               # (lat, lon, radius m)
    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()          # ((lat, lon), ...)

    @property
    def empty(self) -> bool:
        return self.alt_max_m is None and not self.circles and not self.polygons


@dataclass
class MissionFile:
    items: list[MissionItem]
    fence: Fence = field(default_factory=Fence)
    cruise_speed: float | None = None
    hover_speed: float | None = None
    notes: list[str] = field(default_factory=list)   # what was converted on reading (old SAMPLE encoding)
    ignored: list[str] = field(default_factory=list)  # what the file holds that is not read (rally points)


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


def write_plan(items: Sequence[MissionItem], fence: Fence | None = None, cruise_speed: float = 3.0,
               hover_speed: float = 3.0) -> str:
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
    fence = fence or Fence()
    doc = {
        "fileType": "Plan",
        "geoFence": {
            "circles": [{"circle": {"center": [la, lo], "radius": r}, "inclusion": True, "version": 1}
                        for la, lo, r in fence.circles],
            "polygons": [{"inclusion": True, "polygon": [[la, lo] for la, lo in poly], "version": 1}
                         for poly in fence.polygons],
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
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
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
    gf = doc.get("geoFence") or {}
    if not isinstance(gf, dict):
        raise MissionFormatError(f"{source}: geoFence: expected an object")
    circles, polys = [], []
    for k, c in enumerate(_list(gf.get("circles"), f"{source}: geoFence.circles")):
        where = f"{source}: geoFence.circles[{k}]"
        if not isinstance(c, dict) or not isinstance(c.get("circle", {}), dict):
            raise MissionFormatError(f"{where}: expected {{\"circle\": {{\"center\": [lat, lon], \"radius\": m}}}}")
        if not c.get("inclusion", True):
            raise MissionFormatError(f"{where}: exclusion zones are not supported")
        cc = c.get("circle", {})
        center = cc.get("center")
        if not (isinstance(center, list) and len(center) == 2):
            raise MissionFormatError(f"{where}.circle.center: expected [lat, lon], got {center!r}")
        la, lo, r = _finite(center[0], f"{where}.circle.center[0]"), _finite(center[1], f"{where}.circle.center[1]"), \
            _finite(cc.get("radius"), f"{where}.circle.radius")
        if not (-90 <= la <= 90 and -180 <= lo <= 180) or r <= 0:
            raise MissionFormatError(f"{where}: center ({la:g}, {lo:g}) or radius {r:g} m out of range")
        circles.append((la, lo, r))
    for k, pg in enumerate(_list(gf.get("polygons"), f"{source}: geoFence.polygons")):
        where = f"{source}: geoFence.polygons[{k}]"
        if not isinstance(pg, dict):
            raise MissionFormatError(f"{where}: expected an object")
        if not pg.get("inclusion", True):
            raise MissionFormatError(f"{where}: exclusion zones are not supported")
        pts = []
        for j, v in enumerate(_list(pg.get("polygon"), f"{where}.polygon")):
            if not (isinstance(v, list) and len(v) == 2):
                raise MissionFormatError(f"{where}.polygon[{j}]: expected [lat, lon], got {v!r}")
            pts.append((_finite(v[0], f"{where}.polygon[{j}][0]"), _finite(v[1], f"{where}.polygon[{j}][1]")))
        polys.append(tuple(pts))
    alt = gf.get("slungSitlAltMax")
    fence = Fence(None if alt is None else _finite(alt, "geoFence.slungSitlAltMax"), tuple(circles), tuple(polys))
    cs, hs = m.get("cruiseSpeed"), m.get("hoverSpeed")
    items, notes = upgrade_legacy_samples(items)
    return MissionFile(items, fence, None if cs is None else _finite(cs, f"{source}: mission.cruiseSpeed"),
                       None if hs is None else _finite(hs, f"{source}: mission.hoverSpeed"), notes,
                       _rally_ignored(doc, source))


def _rally_ignored(doc: dict, source: str) -> list[str]:
    """A plan's rally points are not read (this vehicle keeps none yet): said, not refused."""
    rp = doc.get("rallyPoints")
    pts = rp.get("points") if isinstance(rp, dict) else None
    if not pts:
        return []
    n = len(pts) if isinstance(pts, list) else 1
    return [f"{source}: rallyPoints: {n} rally point(s) not read: this vehicle keeps no rally points "
            f"(MAV_MISSION_TYPE_RALLY uploads are refused); the mission and the geofence are read"]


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
        return MissionFile(items, notes=notes)
    if kind == "plan":
        return read_plan(text, str(path))
    raise MissionFormatError(f"{path}: neither a QGC WPL 110 file nor a .plan")


def write_mission_file(path: str | Path, items: Sequence[MissionItem], fence: Fence | None = None,
                       speed: float = 3.0) -> str:
    """Write by extension: ``.plan`` = QGC JSON, anything else (``.waypoints``, ``.txt``) = WPL 110.
    Atomic. Returns the format written ("plan" | "wpl")."""

    path = Path(path)
    if path.suffix.lower() == ".plan":
        atomic_write_text(path, write_plan(items, fence, cruise_speed=speed, hover_speed=speed))
        return "plan"
    atomic_write_text(path, write_wpl(items))
    return "wpl"
