"""MAVProxy's fence and rally files, read as `slung-sitl plan --fence FILE / --rally FILE` take them.

* QGC WPL 110 rows of fence items (MAV_CMD_NAV_FENCE_*, seq from 0) or of rally points
  (MAV_CMD_NAV_RALLY_POINT): what MAVProxy's ``fence save`` / ``rally save`` (pymavlink's
  ``MissionItemProtocol_Fence`` / ``_Rally``) and ``slung-sitl plan --fence-out`` / ``--rally-out``
  write;
* MAVProxy's old fence list: one ``lat lon`` a line, the return point first, then the polygon's
  vertices, then a closing point (pymavlink reads it as a return point and an inclusion polygon of
  the lines between: so here);
* MAVProxy's old rally file: ``RALLY lat lon alt break_alt land_dir flags`` lines (alt in m above home).

Every problem names the file and the line or the item (the items' checks are the vehicle's:
:func:`mission.geofence.read_fence`, :func:`mission.geofence.read_rally`).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

from mission.formats import WPL_HEADER, MissionFormatError, read_wpl
from mission.geofence import FENCE_TYPE, RALLY_TYPE, FenceCmd, GeoFence, RallyPoint, Zone, items_kind, numbered, \
    read_fence, read_rally
from mission.items import Frame, MissionItem
from physics.schema import ConfigError, read_text_file

_LATLON = re.compile(r"^\s*[-+0-9.]+\s+[-+0-9.]+\s*$")


def _lines(path) -> tuple[str, list[tuple[int, str]]]:
    try:
        text = read_text_file(Path(path))
    except ConfigError as e:
        raise MissionFormatError(str(e)) from None
    rows = [(n, line.strip()) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    return text, rows


def _number(v: str, where: str) -> float:
    try:
        x = float(v)
    except ValueError:
        raise MissionFormatError(f"{where}: {v[:20]!r} is not a number") from None
    if not math.isfinite(x):
        raise MissionFormatError(f"{where}: {v[:20]!r} is not a finite number")
    return x


def _refused(source: str, what: str, problems) -> MissionFormatError:
    shown = "; ".join(why for _, why in problems[:5])
    more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
    return MissionFormatError(f"{source}: {what}: {shown}{more}")


def _wpl_items(text: str, source: str, kind: str) -> list[MissionItem]:
    items = read_wpl(text, source)
    got = items_kind(items)
    if got != kind:
        raise MissionFormatError(f"{source}: not a {kind} file: it holds {got} items (a {kind} file holds only "
                                 + ("MAV_CMD_NAV_FENCE_* items, 5000-5005)" if kind == "fence"
                                    else "MAV_CMD_NAV_RALLY_POINT items, 5100)"))
    return items


def read_fence_file(path) -> GeoFence:
    """The fence of a MAVProxy fence file (module doc). Raises :class:`MissionFormatError` naming the
    line or the item and why (the vehicle's checks of an upload's items)."""
    source = str(path)
    text, rows = _lines(path)
    if rows and _LATLON.match(rows[0][1]) and not text.lstrip().startswith("QGC WPL"):
        pts = []
        for n, line in rows:
            a = line.split()
            if len(a) != 2:
                raise MissionFormatError(f"{source}: line {n}: {len(a)} columns, MAVProxy's old fence list has "
                                         f"'lat lon' on each line")
            pts.append((_number(a[0], f"{source}: line {n}"), _number(a[1], f"{source}: line {n}")))
        if len(pts) < 5:
            raise MissionFormatError(f"{source}: {len(pts)} points: MAVProxy's old fence list is a return point, "
                                     f"at least 3 vertices and a closing point (5 lines at least)")
        verts = pts[1:-1]
        items = [MissionItem(0, int(FenceCmd.RETURN_POINT), int(Frame.GLOBAL), x=pts[0][0], y=pts[0][1],
                             autocontinue=False, mission_type=FENCE_TYPE)]
        items += [MissionItem(k + 1, int(FenceCmd.POLYGON_INCLUSION), int(Frame.GLOBAL), param1=float(len(verts)),
                              x=la, y=lo, autocontinue=False, mission_type=FENCE_TYPE)
                  for k, (la, lo) in enumerate(verts)]
    else:
        items = _wpl_items(text, source, "fence")
    fence, problems = read_fence(items)
    if problems:
        raise _refused(source, "fence refused", problems)
    return fence


def read_rally_file(path) -> list[RallyPoint]:
    """The rally points of a MAVProxy rally file (module doc); raises :class:`MissionFormatError`."""
    source = str(path)
    text, rows = _lines(path)
    if rows and rows[0][1].upper().startswith("RALLY "):
        items = []
        for n, line in rows:
            a = line.split()
            if len(a) != 7 or a[0].upper() != "RALLY":
                raise MissionFormatError(f"{source}: line {n}: expected 'RALLY lat lon alt break_alt land_dir "
                                         f"flags' (7 columns), found {len(a)} columns")
            la, lo, alt = (_number(v, f"{source}: line {n}") for v in a[1:4])
            items.append(MissionItem(len(items), int(FenceCmd.RALLY_POINT), int(Frame.GLOBAL_RELATIVE_ALT),
                                     x=la, y=lo, z=alt, autocontinue=False, mission_type=RALLY_TYPE))
    else:
        if not text.lstrip().startswith("QGC WPL"):
            raise MissionFormatError(f"{source}: line 1: expected {WPL_HEADER!r} or MAVProxy's 'RALLY ...' lines")
        items = _wpl_items(text, source, "rally")
    points, problems = read_rally(items)
    if problems:
        raise _refused(source, "rally points refused", problems)
    return points


def merged(fence: GeoFence, more: GeoFence) -> GeoFence:
    """``fence`` with the zones of ``more`` after its own, renumbered as a GCS would send them, and the
    return point of either (the caller refuses two: a fence has one at most)."""
    zones: tuple[Zone, ...] = numbered(fence.zones + more.zones)
    return GeoFence(zones, fence.return_point or more.return_point, fence.alt_max_m)
