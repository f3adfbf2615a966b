"""The flight envelope a command, position target, home or mission item must lie in (docs/vehicle.md,
"Bounds"): the one place these limits are defined, checked by the vehicle (commands and targets),
the mission validator (items) and the ``plan`` command. Pure: ENU metres, the EKF origin at (0, 0, 0).

* **Range**: home, every position target and every mission position lie within :data:`MAX_RANGE_M`
  horizontally of the EKF origin (ArduPilot refuses a home far from its EKF origin likewise).
* **Altitude**: a target lies at most the *ceiling* above home — ``FENCE_ALT_MAX`` with the Max Alt fence
  enabled, else :data:`ALT_LIMIT_M` — and at most :data:`ALT_FLOOR_M` below home or below the EKF
  origin, whichever is lower (so the ground at the origin stays inside the envelope when home is set
  higher).
* **Home altitude**: within :data:`HOME_ALT_RANGE_M` of the origin's, ArduCopter's limit
  (``Copter::far_from_EKF_origin``, EKF_ORIGIN_MAX_ALT_KM; a home 1e30 m up would make every RTL
  climb without limit). ArduCopter has no horizontal limit on home; here the range rule applies.
* **Speeds**: a horizontal speed within [:data:`SPEED_MIN_MPS`, :data:`SPEED_MAX_MPS`]; a velocity
  target's magnitude at most :data:`SPEED_MAX_MPS`.
* **Mission capacity**: :data:`MISSION_CAPACITY` items, home included (ArduCopter's on common boards).

Every value must be finite: NaN and infinity are refused anywhere.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

from mission.geofence import ALT_MAX, fences_enabled_by_param

MAX_RANGE_M = 10_000.0      # horizontal distance from the EKF origin, m
ALT_LIMIT_M = 500.0         # highest target above home with the fence off, m
ALT_FLOOR_M = 100.0         # lowest target below home (or the origin, the lower of the two), m
HOME_ALT_RANGE_M = 50_000.0  # |home altitude - origin altitude|, m: ArduCopter's EKF_ORIGIN_MAX_ALT_KM (50 km)
SPEED_MIN_MPS = 0.1
SPEED_MAX_MPS = 20.0
MISSION_CAPACITY = 724      # mission items the vehicle holds (home included); more: MAV_MISSION_NO_SPACE


def finite(*vals) -> bool:
    """Every value is a real, finite number."""
    try:
        return all(not isinstance(v, bool) and math.isfinite(float(v)) for v in vals)
    except (TypeError, ValueError, OverflowError):
        return False


def ceiling(params: Mapping[str, float] | None) -> float:
    """The highest a target may be above home, m: FENCE_ALT_MAX with the fence on (FENCE_ENABLE 1 and
    FENCE_TYPE's Max Alt bit), else ALT_LIMIT_M."""
    params = params if params is not None else {}
    try:
        if fences_enabled_by_param(params) & ALT_MAX:
            return min(float(params.get("FENCE_ALT_MAX", ALT_LIMIT_M)), ALT_LIMIT_M)
    except (TypeError, ValueError):
        pass
    return ALT_LIMIT_M


def range_problem(east: float, north: float) -> str:
    """Why a horizontal position (ENU m from the origin) is refused, or ""."""
    if not finite(east, north):
        return "position is not a finite number"
    d = math.hypot(east, north)
    if d > MAX_RANGE_M:
        return f"{d / 1000:.1f} km from the EKF origin (limit {MAX_RANGE_M / 1000:g} km)"
    return ""


def floor_below_home(home_up: float = 0.0) -> float:
    """How far below home (m) a target may be, home ``home_up`` m above the origin."""
    return ALT_FLOOR_M + max(0.0, float(home_up))


def altitude_problem(rel_home: float, params: Mapping[str, float] | None, home_up: float = 0.0) -> str:
    """Why an altitude ``rel_home`` m above home is refused, or "" (home ``home_up`` m above the origin)."""
    if not finite(rel_home):
        return "altitude is not a finite number"
    top = ceiling(params)
    if rel_home > top:
        why = "FENCE_ALT_MAX" if top < ALT_LIMIT_M else "the altitude limit"
        return f"altitude {rel_home:g} m above home exceeds {why} {top:g} m"
    floor = floor_below_home(home_up)
    if rel_home < -floor:
        return f"altitude {rel_home:g} m is more than {floor:g} m below home"
    return ""


def target_problem(pos_enu: Sequence[float], home_enu: Sequence[float], params) -> str:
    """Why a position target (ENU m) is refused, or ""."""
    if len(pos_enu) != 3 or not finite(*pos_enu):
        return "target is not a finite position"
    return range_problem(pos_enu[0], pos_enu[1]) or \
        altitude_problem(pos_enu[2] - home_enu[2], params, home_enu[2])


def envelope(home_enu: Sequence[float], params) -> tuple[float, float, float]:
    """(lowest z, highest z, farthest horizontal distance from the origin), m ENU: where a target is
    inside the envelope of :func:`target_problem` (strictly inside these limits)."""
    z = float(home_enu[2])
    return z - floor_below_home(z), z + ceiling(params), MAX_RANGE_M


def home_problem(pos_enu: Sequence[float]) -> str:
    """Why a home (ENU m) is refused, or ""."""
    if len(pos_enu) != 3 or not finite(*pos_enu):
        return "home is not a finite position"
    p = range_problem(pos_enu[0], pos_enu[1])
    if p:
        return f"home {p}"
    if abs(pos_enu[2]) > HOME_ALT_RANGE_M:
        return f"home altitude {pos_enu[2]:g} m from the origin's exceeds {HOME_ALT_RANGE_M:g} m"
    return ""


def velocity_problem(vel_enu: Sequence[float]) -> str:
    """Why a velocity target (ENU m/s) is refused, or ""."""
    if len(vel_enu) != 3 or not finite(*vel_enu):
        return "velocity is not finite"
    s = math.sqrt(sum(float(v) * float(v) for v in vel_enu))
    if s > SPEED_MAX_MPS:
        return f"velocity {s:g} m/s exceeds {SPEED_MAX_MPS:g} m/s"
    return ""


def clip_to_envelope(pos_enu: Sequence[float], home_enu: Sequence[float], params) -> tuple[float, float, float]:
    """The nearest point of the envelope to ``pos_enu`` (where a velocity target is stopped)."""
    e, n, u = (float(v) for v in pos_enu)
    d = math.hypot(e, n)
    if d > MAX_RANGE_M:
        e, n = e * MAX_RANGE_M / d, n * MAX_RANGE_M / d
    u = min(max(u, home_enu[2] - floor_below_home(home_enu[2])), home_enu[2] + ceiling(params))
    return (e, n, u)
