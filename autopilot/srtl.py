"""SMART_RTL's path: where the vehicle has flown since arming, kept to retrace it home (ArduPilot's
``AP_SmartRTL``).

From arming (the first point: where it armed) the vehicle's estimated position is sampled with the
flight recorder's samples (10 Hz; ArduCopter's 3 Hz) while it flies in any mode but SMART_RTL; a
sample further than ``SRTL_ACCURACY`` from the last point becomes a point. ``SRTL_POINTS`` points fit; when the path is full it is simplified
(Ramer-Douglas-Peucker within half the accuracy, as SMARTRTL_SIMPLIFY_EPSILON) and cleared of loops
(two stretches closer than the accuracy: what lies between them is cut, as the pruning); if that frees
nothing the path is deactivated with ArduPilot's text ``SmartRTL deactivated: buffer full`` and
SMART_RTL is refused for the rest of the flight (the failsafes then fly RTL: "SmartRTL Unavailable").
Pure: simulation time and ENU metres are passed in.
"""
from __future__ import annotations

import math



def _seg_dist(p, a, b) -> float:
    """Distance from point ``p`` to the segment a-b (3-D)."""
    ab = [y - x for x, y in zip(a, b)]
    n2 = sum(c * c for c in ab)
    if n2 <= 0.0:
        return math.dist(p, a)
    u = max(0.0, min(1.0, sum((pi - ai) * c for pi, ai, c in zip(p, a, ab)) / n2))
    return math.dist(p, [ai + u * c for ai, c in zip(a, ab)])


def _segments_dist(a, b, c, d, steps: int = 8) -> float:
    """Approximate closest distance between segments a-b and c-d (sampled along a-b)."""
    return min(_seg_dist([ai + (bi - ai) * k / steps for ai, bi in zip(a, b)], c, d) for k in range(steps + 1))


def simplify(points: list, eps: float) -> list:
    """Ramer-Douglas-Peucker: the points kept so that none removed is further than ``eps`` (m) from
    the simplified path (iterative; the first and last are kept)."""
    if len(points) < 3:
        return list(points)
    keep = [False] * len(points)
    keep[0] = keep[-1] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        far, at = 0.0, -1
        for k in range(i + 1, j):
            d = _seg_dist(points[k], points[i], points[j])
            if d > far:
                far, at = d, k
        if at >= 0 and far > eps:
            keep[at] = True
            stack += [(i, at), (at, j)]
    return [p for p, k in zip(points, keep) if k]


def prune_loops(points: list, delta: float) -> list:
    """Cut the loops: where a later stretch of the path comes within ``delta`` (m) of an earlier one,
    the points between them go (the earliest such pair first)."""
    pts = list(points)
    i = 0
    while i + 3 < len(pts):
        cut = None
        for j in range(len(pts) - 2, i + 1, -1):
            if _segments_dist(pts[i], pts[i + 1], pts[j], pts[j + 1]) < delta:
                cut = j
                break
        if cut is not None:
            del pts[i + 1:cut + 1]
        i += 1
    return pts


class SmartRtlPath:
    """The path of one vehicle (``params``: SRTL_POINTS, SRTL_ACCURACY). ``why`` says why SMART_RTL
    is unavailable ("" when it is available)."""

    def __init__(self, params):
        self.params = params
        self.capacity = 0                                # SRTL_POINTS, read at arming
        self.points: list[tuple[float, float, float]] = []
        self.why = "SmartRTL: no path recorded (not armed)"

    @property
    def active(self) -> bool:
        return not self.why

    def start(self, pos) -> None:
        """Arming: the path starts at ``pos`` (m ENU), SRTL_POINTS long."""
        self.capacity = int(self.params["SRTL_POINTS"])
        if self.capacity <= 0:
            self.why, self.points = "SmartRTL: SRTL_POINTS is 0", []
            return
        self.points = [tuple(float(x) for x in pos)]
        self.why = ""

    def sample(self, pos) -> str:
        """A sample of the position (m ENU); a text when the path is deactivated."""
        if not self.active:
            return ""
        acc = self.params.si("SRTL_ACCURACY")
        if math.dist(pos, self.points[-1]) < acc:
            return ""
        p = tuple(float(x) for x in pos)
        if len(self.points) >= self.capacity:
            self.points = prune_loops(simplify(self.points, 0.5 * acc), 0.99 * acc)
            if len(self.points) >= self.capacity:
                self.why, self.points = "SmartRTL deactivated: buffer full", []
                return self.why
        self.points.append(p)
        return ""

    def take(self) -> list:
        """The path to fly home: the points newest first, ending where the vehicle armed; the path
        keeps nothing (:meth:`give_back` returns what was not flown)."""
        route = list(reversed(self.points))
        self.points = []
        return route

    def give_back(self, route) -> None:
        """``route`` (newest first) was not flown: it is the path again, before anything recorded since."""
        if self.active:
            self.points = list(reversed(route)) + self.points
