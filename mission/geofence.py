"""Fences and rally points as items: what MAV_MISSION_TYPE_FENCE and MAV_MISSION_TYPE_RALLY carry, their
grammar and its checks (ArduPilot's ``AC_PolyFence_loader::validate_fence``, ``MissionItemProtocol_Fence``
and ``_Rally``), the zones in the local frame (one packing for the vehicle's checks and a plan's).

A fence is a list of :class:`mission.items.MissionItem` s (mission_type 1), each a MAV_CMD_NAV_FENCE_*:

* a polygon is ``n`` consecutive POLYGON_VERTEX_INCLUSION (5001) or _EXCLUSION (5002) items, each with
  ``param1 = n`` (3..255) and its vertex in x/y (lat/lon, degrees); several polygons follow each other;
* a circle is one CIRCLE_INCLUSION (5003) or _EXCLUSION (5004) item: centre in x/y, radius (m) in
  param1 (> 0); HOME_CIRCLE_INCLUSION (5005, MAVProxy's ``fence addhomecircle``) is an inclusion circle
  around home;
* RETURN_POINT (5000), one at most: where a fence breach's return goes (kept and served; ArduCopter
  flies RTL, which ignores it);
* frames: the global ones (altitudes are not used), as ArduPilot.

The vehicle must stay inside every inclusion zone and outside every exclusion zone. A rally list is
MAV_CMD_NAV_RALLY_POINT (5100) items in a frame relative to home (ArduPilot's only ones), the altitude
above home in z. Every problem names its item, the field, the value and why, and carries the
MAV_MISSION_RESULT to NACK with (the lower-case name: ``mission.status.Result.code``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum
from typing import Callable, Sequence

import numpy as np

from mission.items import Frame, MissionItem, command_name
from physics.geo import LocalFrame
from physics.geometry import ZONE_EXCLUSION, ZONE_HOME_INCLUSION, ZONE_INCLUSION, zones_check

FENCE_TYPE, RALLY_TYPE = 1, 2        # MAV_MISSION_TYPE_FENCE, MAV_MISSION_TYPE_RALLY
ALT_MAX, CIRCLE, POLYGON, ALT_MIN = 1, 2, 4, 8          # the FENCE_TYPE parameter's bits (AC_FENCE_TYPE_*)
MAX_VERTICES = 255                   # a polygon's vertex count travels as a uint8 (ArduPilot)
FENCE_CAPACITY = 512                 # fence items the vehicle keeps (beyond: MAV_MISSION_NO_SPACE)
RALLY_CAPACITY = 20                  # rally points (ArduPilot's storage holds 20 on most boards)
RALLY_ALT_MAX = 32767.0              # m: ArduPilot stores a rally altitude as int16 metres


class FenceCmd(IntEnum):
    """The MAV_CMDs of a fence and of rally points."""

    RETURN_POINT = 5000
    POLYGON_INCLUSION = 5001
    POLYGON_EXCLUSION = 5002
    CIRCLE_INCLUSION = 5003
    CIRCLE_EXCLUSION = 5004
    HOME_CIRCLE_INCLUSION = 5005     # ArduPilot 4.6's (MAVProxy sends it); not in pymavlink 2.4's dialect
    RALLY_POINT = 5100


POLYGON_CMDS = frozenset({FenceCmd.POLYGON_INCLUSION, FenceCmd.POLYGON_EXCLUSION})
CIRCLE_CMDS = frozenset({FenceCmd.CIRCLE_INCLUSION, FenceCmd.CIRCLE_EXCLUSION, FenceCmd.HOME_CIRCLE_INCLUSION})
FENCE_CMDS = POLYGON_CMDS | CIRCLE_CMDS | {FenceCmd.RETURN_POINT}


def fences_enabled_by_param(params) -> int:
    """The FENCE_TYPE bits FENCE_ENABLE = 1 enables (0 with FENCE_ENABLE 0): what a check that sees only
    the parameters (a mission's items, the envelope's ceiling) takes as on. The fence in flight
    (``autopilot.fence``) also knows DO_FENCE_ENABLE and the auto-enables."""
    try:
        return int(params.get("FENCE_TYPE", 7)) & 15 if int(params.get("FENCE_ENABLE", 0) or 0) >= 1 else 0
    except (TypeError, ValueError):
        return 0
#: frames a fence item may use: the global ones (ArduPilot's MissionItemProtocol_Fence); z is not used
FENCE_FRAMES = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT,
                          Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
#: a rally point's altitude is above home (ArduPilot's MissionItemProtocol_Rally takes these only)
RALLY_FRAMES = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})

Problem = tuple[str, str]            # (Result.code: a MAV_MISSION_RESULT's lower-case name, the reason)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _where(it: MissionItem) -> str:
    return f"item {it.seq} ({command_name(it.command)})"


def _lat_lon_problem(it: MissionItem) -> Problem | None:
    if not (_finite(it.x) and -90.0 <= it.x <= 90.0):
        return "invalid_param5_x", f"{_where(it)} x: latitude {it.x:g} is outside [-90, 90]"
    if not (_finite(it.y) and -180.0 <= it.y <= 180.0):
        return "invalid_param6_y", f"{_where(it)} y: longitude {it.y:g} is outside [-180, 180]"
    if it.x == 0.0 and it.y == 0.0:
        return "invalid_param5_x", f"{_where(it)} x/y: 0, 0 is no position"
    return None


# ---- the zones --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Zone:
    """One zone of a fence: a polygon (``vertices``, (lat, lon) degrees) or a ``circle`` (``centre``, or
    None: around home; ``radius_m``); ``first``..``last`` the items it came from."""

    inclusion: bool
    vertices: tuple[tuple[float, float], ...] = ()
    centre: tuple[float, float] | None = None
    radius_m: float = 0.0
    first: int = 0
    last: int = 0
    circle: bool = False

    @property
    def is_circle(self) -> bool:
        return self.circle

    def describe(self) -> str:
        """"inclusion polygon (items 0-4)", "exclusion circle (item 5)", "home circle (item 6)"."""
        kind = "inclusion" if self.inclusion else "exclusion"
        shape = ("home circle" if self.centre is None else f"{kind} circle") if self.is_circle else f"{kind} polygon"
        where = f"item {self.first}" if self.first == self.last else f"items {self.first}-{self.last}"
        return f"{shape} ({where})"


@dataclass(frozen=True)
class GeoFence:
    """A fence: its ``zones``, the breach ``return_point`` (lat, lon, alt above home m; None), and a
    plan's ceiling ``alt_max_m`` (a .plan file's own key: on the vehicle the ceiling is FENCE_ALT_MAX)."""

    zones: tuple[Zone, ...] = ()
    return_point: tuple[float, float, float] | None = None
    alt_max_m: float | None = None

    @property
    def empty(self) -> bool:
        return not self.zones and self.return_point is None and self.alt_max_m is None

    @property
    def polygons(self) -> tuple[Zone, ...]:
        return tuple(z for z in self.zones if not z.is_circle)

    @property
    def circles(self) -> tuple[Zone, ...]:
        return tuple(z for z in self.zones if z.is_circle)

    def items(self) -> list[MissionItem]:
        """The fence as the items a GCS uploads (QGC's GeoFenceManager encoding: polygons, then circles,
        then the return point; MAV_FRAME_GLOBAL, autocontinue 0)."""
        out: list[MissionItem] = []

        def add(cmd, p1=0.0, x=0.0, y=0.0, z=0.0, frame=Frame.GLOBAL):
            out.append(MissionItem(len(out), int(cmd), int(frame), param1=float(p1), x=x, y=y, z=z,
                                   autocontinue=False, mission_type=FENCE_TYPE))
        for zone in self.polygons:
            cmd = FenceCmd.POLYGON_INCLUSION if zone.inclusion else FenceCmd.POLYGON_EXCLUSION
            for la, lo in zone.vertices:
                add(cmd, len(zone.vertices), la, lo)
        for zone in self.circles:
            if zone.centre is None:
                add(FenceCmd.HOME_CIRCLE_INCLUSION, zone.radius_m)
            else:
                add(FenceCmd.CIRCLE_INCLUSION if zone.inclusion else FenceCmd.CIRCLE_EXCLUSION, zone.radius_m,
                    *zone.centre)
        if self.return_point is not None:
            la, lo, alt = self.return_point
            add(FenceCmd.RETURN_POINT, 0.0, la, lo, alt, Frame.GLOBAL_RELATIVE_ALT)
        return out


def numbered(zones) -> tuple[Zone, ...]:
    """The zones with the item numbers :meth:`GeoFence.items` gives them (polygons first, then the
    circles), so that a problem found in a file names the item a GCS would send."""
    out, n = [], 0
    for z in [z for z in zones if not z.circle] + [z for z in zones if z.circle]:
        size = 1 if z.circle else max(1, len(z.vertices))
        out.append(replace(z, first=n, last=n + size - 1))
        n += size
    return tuple(out)


def items_kind(items) -> str:
    """"fence" when every item is a fence item, "rally" when every one is a rally point, else "mission"."""
    cmds = {int(it.command) for it in items}
    if cmds and cmds <= {int(c) for c in FENCE_CMDS}:
        return "fence"
    if cmds == {int(FenceCmd.RALLY_POINT)}:
        return "rally"
    return "mission"


def fence_item_problem(it: MissionItem) -> Problem | None:
    """The sanity of one uploaded fence item (what ArduPilot checks as it arrives): a fence command, a
    global frame, a finite param1, a vertex count of 3..255, a radius > 0, a position."""
    cmd = int(it.command)
    if cmd not in FENCE_CMDS:
        return "unsupported", (f"{_where(it)}: not a fence item (a fence holds MAV_CMD_NAV_FENCE_* items, "
                               f"5000-5005)")
    if int(it.frame) not in FENCE_FRAMES:
        return "unsupported_frame", f"{_where(it)} frame: {int(it.frame)} is not a global frame (0, 3, 5, 6, 10, 11)"
    if not _finite(it.param1):
        return "invalid_param1", f"{_where(it)} param1: {it.param1:g} is not a number"
    if cmd in POLYGON_CMDS:
        n = it.param1
        if n != int(n) or not 3 <= n <= MAX_VERTICES:
            return "invalid_param1", (f"{_where(it)} param1: vertex count {n:g}: a polygon has 3 to "
                                      f"{MAX_VERTICES} vertices")
    if cmd in CIRCLE_CMDS and not it.param1 > 0.0:
        return "invalid_param1", f"{_where(it)} param1: radius {it.param1:g} m: a circle's radius must be > 0"
    if cmd != FenceCmd.HOME_CIRCLE_INCLUSION:
        return _lat_lon_problem(it)
    return None


def read_fence(items: Sequence[MissionItem]) -> tuple[GeoFence, list[Problem]]:
    """The fence the items describe and the problems of the list (each item's, then the list's: a
    polygon's vertex count that disagrees with its items, a polygon type changing before it is complete,
    several return points). With problems the fence returned is what could be read."""
    problems: list[Problem] = []
    zones: list[Zone] = []
    ret = None
    run: list[MissionItem] = []           # the polygon being read

    def close_run(next_it: MissionItem | None):
        first = run[0]
        n = int(first.param1)
        if len(run) != n:
            what = f"the next item {next_it.seq} is {command_name(next_it.command)}" if next_it is not None \
                else "the list ends"
            problems.append(("failed", f"items {first.seq}-{run[-1].seq} ({command_name(first.command)}): "
                                       f"{len(run)} vertices where param1 says {n} ({what})"))
        else:
            zones.append(Zone(first.command == FenceCmd.POLYGON_INCLUSION, tuple((v.x, v.y) for v in run),
                              first=first.seq, last=run[-1].seq))
        run.clear()

    for it in items:
        p = fence_item_problem(it)
        if p is not None:
            problems.append(p)
            continue
        cmd = int(it.command)
        if cmd in POLYGON_CMDS:
            if run and (cmd != run[0].command or it.param1 != run[0].param1):
                close_run(it)
            run.append(it)
            if len(run) == int(it.param1):
                close_run(None)
            continue
        if run:
            close_run(it)
        if cmd in CIRCLE_CMDS:
            home = cmd == FenceCmd.HOME_CIRCLE_INCLUSION
            zones.append(Zone(cmd != FenceCmd.CIRCLE_EXCLUSION, centre=None if home else (it.x, it.y),
                              radius_m=float(it.param1), first=it.seq, last=it.seq, circle=True))
        elif ret is not None:
            problems.append(("failed", f"{_where(it)}: a second return point (a fence has one at most)"))
        else:
            z = float(it.z) if _finite(it.z) else 0.0
            ret = (it.x, it.y, z)
    if run:
        close_run(None)
    return GeoFence(tuple(zones), ret), problems


# ---- the zones in the local frame -------------------------------------------------------------------

def _segments_cross(a, b, c, d) -> bool:
    """The segments ab and cd share a point (touching counts)."""
    def orient(p, q, r):
        v = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on(p, q, r):
        return min(p[0], q[0]) - 1e-9 <= r[0] <= max(p[0], q[0]) + 1e-9 and \
            min(p[1], q[1]) - 1e-9 <= r[1] <= max(p[1], q[1]) + 1e-9
    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 != o2 and o3 != o4:
        return True
    return ((o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) or (o3 == 0 and on(c, d, a))
            or (o4 == 0 and on(c, d, b)))


def polygon_problem(points) -> str:
    """Why the polygon ``points`` ((x, y) m, closed implicitly) is not a simple polygon ("" if it is):
    two edges that cross or touch (other than neighbours at their shared vertex), or no area."""
    n = len(points)
    for i in range(n):
        if math.dist(points[i], points[(i + 1) % n]) < 1e-3:
            return f"vertices {i} and {(i + 1) % n} are the same point"
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue                     # neighbours share a vertex
            if _segments_cross(a, b, points[j], points[(j + 1) % n]):
                return f"edge {i}-{(i + 1) % n} crosses edge {j}-{(j + 1) % n} (the polygon intersects itself)"
    area = 0.5 * abs(sum(points[i][0] * points[(i + 1) % n][1] - points[(i + 1) % n][0] * points[i][1]
                         for i in range(n)))
    if area < 1e-2:
        return "its vertices lie on a line (no area)"
    return ""


@dataclass(frozen=True)
class LocalZones:
    """A fence's zones in a local ENU frame, packed for :func:`physics.geometry.zones_check`: ``verts``
    (n, 2) m, ``starts`` (polygons + 1), ``incl`` (polygons), ``circ`` (circles, 4); ``zones`` the
    :class:`Zone` of each index (polygons, then circles, as the kernel numbers them)."""

    verts: np.ndarray
    starts: np.ndarray
    incl: np.ndarray
    circ: np.ndarray
    zones: tuple[Zone, ...]

    @property
    def count(self) -> int:
        return len(self.zones)

    def check(self, x: float, y: float, reach: float, home_xy) -> tuple[Zone | None, float]:
        """(the first zone breached at (x, y) by a body of ``reach`` m, or None; the clearance, m)."""
        i, clear = zones_check(float(x), float(y), float(reach), self.verts, self.starts, self.incl,
                               self.circ, float(home_xy[0]), float(home_xy[1]))
        return (self.zones[i] if i >= 0 else None), float(clear)


def local_zones(fence: GeoFence, to_en: Callable[[float, float], tuple[float, float]]) -> LocalZones:
    """The zones of ``fence`` in the frame of ``to_en(lat, lon) -> (east, north)`` m."""
    polys, circles = fence.polygons, fence.circles
    pts = [to_en(la, lo) for z in polys for la, lo in z.vertices]
    starts = np.cumsum([0] + [len(z.vertices) for z in polys]).astype(np.int64)
    circ = np.zeros((len(circles), 4))
    for k, z in enumerate(circles):
        if z.centre is None:
            circ[k] = (0.0, 0.0, z.radius_m, ZONE_HOME_INCLUSION)
        else:
            circ[k] = (*to_en(*z.centre), z.radius_m, ZONE_INCLUSION if z.inclusion else ZONE_EXCLUSION)
    return LocalZones(np.asarray(pts, dtype=np.float64).reshape(-1, 2), starts,
                      np.array([1.0 if z.inclusion else 0.0 for z in polys]), circ, polys + circles)


def frame_of(fence: GeoFence) -> Callable[[float, float], tuple[float, float]]:
    """A ``to_en`` for a fence on its own: the local frame at its first point."""
    first = next(((z.vertices[0] if z.vertices else z.centre) for z in fence.zones
                  if z.vertices or z.centre is not None), (0.0, 0.0))
    f = LocalFrame(first[0], first[1], 0.0)
    return lambda la, lo: f.to_enu(la, lo, 0.0)[:2]


def geometry_problems(fence: GeoFence, to_en=None) -> list[Problem]:
    """The polygons that are not simple (self-intersecting, repeated vertices, no area), named by
    their items (MAV_MISSION_ERROR, as ArduPilot refuses a fence it cannot load)."""
    to_en = to_en or frame_of(fence)
    out = []
    for z in fence.polygons:
        if len(z.vertices) < 3:
            continue                        # (the items' vertex count says so)
        why = polygon_problem([to_en(la, lo) for la, lo in z.vertices])
        if why:
            out.append(("failed", f"{z.describe()}: {why}"))
    return out


def breach_at(local: LocalZones, xy, home_xy, reach: float = 0.0) -> Zone | None:
    """The first zone a body at ``xy`` (m) breaches, or None."""
    return local.check(xy[0], xy[1], reach, home_xy)[0]


def fence_problems(fence: GeoFence, to_en=None) -> list[Problem]:
    """Everything wrong with a fence read from a file: its items' problems as a GCS would upload them
    (:meth:`GeoFence.items`, :func:`read_fence`), a polygon without vertices, then its shapes."""
    problems = [("invalid_param1", f"{z.describe()}: no vertices") for z in fence.polygons if not z.vertices]
    problems += read_fence(fence.items())[1]
    return problems or geometry_problems(fence, to_en)


def grown(points, margin: float) -> list[tuple[float, float]]:
    """The polygon ``points`` ((x, y) m) grown outwards by ``margin`` m (each edge moved out, the vertices
    mitred): a water outline plus its shore. A concave corner sharper than 90 deg or an edge shorter
    than the margin may fold the result: :func:`polygon_problem` says so."""
    pts = [(float(x), float(y)) for x, y in points]
    n = len(pts)
    area2 = sum(pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n))
    if area2 < 0:
        pts = pts[::-1]                      # counter-clockwise: the outward normal of (dx, dy) is (dy, -dx)
    out = []
    for i in range(n):
        (px, py), (vx, vy), (nx_, ny_) = pts[i - 1], pts[i], pts[(i + 1) % n]
        ax, ay, bx, by = vx - px, vy - py, nx_ - vx, ny_ - vy
        la, lb = math.hypot(ax, ay) or 1.0, math.hypot(bx, by) or 1.0
        n1, n2 = (ay / la, -ax / la), (by / lb, -bx / lb)
        k = margin / max(0.25, 1.0 + n1[0] * n2[0] + n1[1] * n2[1])
        out.append((vx + k * (n1[0] + n2[0]), vy + k * (n1[1] + n2[1])))
    return out


# ---- rally points ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class RallyPoint:
    """A rally point: ``lat``, ``lon`` (deg), ``alt_m`` above home; ``seq`` its item."""

    lat: float
    lon: float
    alt_m: float
    seq: int = 0

    def item(self, seq: int | None = None) -> MissionItem:
        """As QGC's RallyPointManager sends it (GLOBAL_RELATIVE_ALT, autocontinue 0)."""
        return MissionItem(self.seq if seq is None else seq, int(FenceCmd.RALLY_POINT), int(Frame.GLOBAL_RELATIVE_ALT),
                           x=self.lat, y=self.lon, z=self.alt_m, autocontinue=False, mission_type=RALLY_TYPE)


def rally_item_problem(it: MissionItem) -> Problem | None:
    """One uploaded rally item's sanity, as ArduPilot's MissionItemProtocol_Rally: NAV_RALLY_POINT, a
    frame relative to home, a position, an altitude ArduPilot can store (int16 m)."""
    if int(it.command) != FenceCmd.RALLY_POINT:
        return "unsupported", f"{_where(it)}: not a rally point (a rally list holds MAV_CMD_NAV_RALLY_POINT, 5100)"
    if int(it.frame) not in RALLY_FRAMES:
        return "unsupported_frame", (f"{_where(it)} frame: {int(it.frame)}: a rally point's altitude is above home "
                                     f"(frame 3 GLOBAL_RELATIVE_ALT or 6)")
    p = _lat_lon_problem(it)
    if p is not None:
        return p
    if not (_finite(it.z) and -RALLY_ALT_MAX <= it.z <= RALLY_ALT_MAX):
        return "invalid_param7", f"{_where(it)} z: altitude {it.z:g} m is not a number in [-32767, 32767]"
    return None


def read_rally(items: Sequence[MissionItem]) -> tuple[list[RallyPoint], list[Problem]]:
    """The rally points of the items, and their problems."""
    problems = [p for p in (rally_item_problem(it) for it in items) if p is not None]
    return [RallyPoint(it.x, it.y, float(it.z), it.seq) for it in items if rally_item_problem(it) is None], problems


def rally_limit_problems(points: Sequence[RallyPoint], home_latlon, limit_m: float, to_en) -> list[Problem]:
    """Rally points farther than ``limit_m`` (RALLY_LIMIT_KM; <= 0: no limit) from home: a point the
    vehicle would never fly to (ArduCopter's RTL takes home instead), so a mistake (MAV_MISSION_ERROR)."""
    if limit_m <= 0:
        return []
    hx, hy = to_en(*home_latlon)
    out = []
    for p in points:
        x, y = to_en(p.lat, p.lon)
        d = math.hypot(x - hx, y - hy)
        if d > limit_m:
            out.append(("failed", f"item {p.seq} (NAV_RALLY_POINT): {d:.0f} m from home, beyond RALLY_LIMIT_KM "
                                  f"{limit_m / 1000.0:g} km (RTL would never go there)"))
    return out
