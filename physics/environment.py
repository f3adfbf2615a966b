"""The plant's surroundings: wind, water bodies and their current, and the band-limited white noise
on the angular accelerations (seed §4.3). Presets ``calm`` and ``thesis`` (chapter 4).

Fluid laws follow chapter 4: speed and azimuth are constants plus up to three sines; the polar angle
is constant. Angles: ``polar`` from +Z (90 deg = horizontal), ``azimuth`` from +X (East) towards +Y
(North); the vector is where the fluid goes (ERRATA 19). The thesis' wind (theta = 45 deg) read this
way has a 2.47 m/s upward component; we keep that reading (documented in docs/physics.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Sequence

import numpy as np

from physics import layout as Lx
from physics.dynamics import fluid_velocity
from physics.geometry import as_polygon, distance_to_polygon_edge, point_in_polygon
from physics.schema import ConfigError, Field
from physics.terrain import BANK_MARGIN, box_clear


@dataclass(frozen=True)
class FluidLaw:
    """u(t) = speed + sum A sin(w t + phase); az(t) likewise (deg); polar constant (deg)."""

    speed: float = 0.0
    speed_sines: tuple[tuple[float, float, float], ...] = ()   # (amplitude m/s, omega rad/s, phase rad)
    azimuth_deg: float = 0.0
    azimuth_sines: tuple[tuple[float, float, float], ...] = ()  # (amplitude deg, omega rad/s, phase rad)
    polar_deg: float = 90.0
    t_on: float = 0.0  # s; zero before

    def pack(self) -> np.ndarray:
        v = np.zeros(Lx.LAW.SIZE)
        v[Lx.LAW.T_ON] = self.t_on
        v[Lx.LAW.SPEED] = self.speed
        for k, (a, w, ph) in enumerate(self.speed_sines[:3]):
            j = Lx.LAW.SPEED_SINES + 3 * k
            v[j:j + 3] = (a, w, ph)
        v[Lx.LAW.AZ] = math.radians(self.azimuth_deg)
        for k, (a, w, ph) in enumerate(self.azimuth_sines[:3]):
            j = Lx.LAW.AZ_SINES + 3 * k
            v[j:j + 3] = (math.radians(a), w, ph)
        v[Lx.LAW.POLAR] = math.radians(self.polar_deg)
        return v

    def velocity(self, t: float) -> np.ndarray:
        """Fluid velocity (ENU, m/s) at time t."""
        out = np.zeros(3)
        fluid_velocity(self.pack(), 0, float(t), out)
        return out


THESIS_WIND = FluidLaw(speed=3.5, speed_sines=((0.01, 0.04, 0.0), (0.08, 0.1, 0.0)),
                       azimuth_deg=30.0, azimuth_sines=((5.0, 1.0, 0.0), (3.0, 0.03, 0.0)), polar_deg=45.0)
THESIS_CURRENT = FluidLaw(speed=0.7, speed_sines=((0.01, 3.0, 0.0), (0.08, 0.1, 0.0)),
                          azimuth_deg=30.0, azimuth_sines=((5.0, 0.05, 0.0), (3.0, 0.1, 0.0)), polar_deg=90.0)


@dataclass(frozen=True)
class WaterBody:
    """A region (polygon in local ENU x/y, m: the waterline) filled with water up to ``surface_z``
    (m, ENU) over a flat bottom at ``bottom_z``. The bank is a plane through the waterline at
    ``bank_deg`` from the horizontal (90 = a vertical wall): it descends into the water to the bottom
    and rises on land to the ground height (``contact.ground_z``); see docs/physics.md, Shores."""

    name: str
    polygon: tuple[tuple[float, float], ...]
    surface_z: float
    bottom_z: float
    bank_deg: float = 90.0

    def __post_init__(self) -> None:
        BANK_DEG.check(self.bank_deg, f"water body {self.name!r}: bank_deg")
        if not self.bottom_z < self.surface_z:
            raise ConfigError(f"water body {self.name!r}: bottom_z {self.bottom_z:g} m must be below "
                              f"surface_z {self.surface_z:g} m")

    def contains(self, x: float, y: float) -> bool:
        """(x, y) over this body's water (the kernel's test)."""
        return point_in_polygon(x, y, self.polygon)

    def distance_to_shore(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the polygon's edge."""
        return distance_to_polygon_edge(x, y, self.polygon)

    @property
    def depth(self) -> float:
        return self.surface_z - self.bottom_z


@dataclass(frozen=True)
class Noise:
    """Band-limited white noise on the three angular accelerations (seed §4.3, ERRATA 21):
    a held sample every ``sample_time`` s with standard deviation sqrt(power / sample_time) rad/s^2."""

    power: float = 0.0
    sample_time: float = 0.1

    @property
    def sigma(self) -> float:
        return math.sqrt(self.power / self.sample_time) if self.power > 0 else 0.0


@dataclass(frozen=True)
class Environment:
    wind: FluidLaw = field(default_factory=FluidLaw)
    current: FluidLaw = field(default_factory=FluidLaw)
    water: tuple[WaterBody, ...] = ()
    noise: Noise = field(default_factory=Noise)

    @classmethod
    def preset(cls, name: str, water: Sequence[WaterBody] = ()) -> "Environment":
        if name == "calm":
            return cls(water=tuple(water))
        if name == "thesis":
            return cls(wind=THESIS_WIND, current=THESIS_CURRENT, water=tuple(water))
        raise ConfigError(f"unknown environment preset {name!r} (known: calm, thesis)")

    def with_water(self, water: Sequence[WaterBody]) -> "Environment":
        return replace(self, water=tuple(water))

    def pack(self, ground_z: float = 0.0):
        """The kernel's vectors: (env, the :class:`WaterTable`); ``ground_z`` (m) is the ground beside
        the water (the banks' top)."""
        env = np.concatenate([self.wind.pack(), self.current.pack()])
        return env, _pack_water(self.water, ground_z)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, source: str = "<dict>",
                  water: Sequence[WaterBody] = ()) -> "Environment":
        """``{preset: calm|thesis, wind: {...}, current: {...}, noise: {power, sample_time}}``."""
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: environment must be a mapping (preset, wind, current, noise), "
                              f"got {data!r}")
        known = {"preset", "wind", "current", "noise"}
        for k in data:
            if k not in known:
                raise ConfigError(f"{source}: unknown key 'environment.{k}' (known: {', '.join(sorted(known))})")
        env = cls.preset(str(data.get("preset", "calm")), water)
        if "wind" in data:
            env = replace(env, wind=_law(data["wind"], env.wind, f"{source}: environment.wind"))
        if "current" in data:
            env = replace(env, current=_law(data["current"], env.current, f"{source}: environment.current"))
        if "noise" in data:
            nd = data["noise"] or {}
            if not isinstance(nd, dict) or set(nd) - {"power", "sample_time"}:
                raise ConfigError(f"{source}: environment.noise takes power and sample_time")
            power = NOISE_POWER.check(nd.get("power", 0.0), f"{source}: environment.noise.power")
            ts = NOISE_TS.check(nd.get("sample_time", 0.1), f"{source}: environment.noise.sample_time")
            env = replace(env, noise=Noise(power, ts))
        return env


NOISE_POWER = Field("power", "float", 0.0, 0.0, 10.0, "(rad/s^2)^2 s", "noise power")
NOISE_TS = Field("sample_time", "float", 0.1, 1e-4, 10.0, "s", "noise sample time")
LAW_FIELDS = {
    "speed": Field("speed", "float", 0.0, 0.0, 1e4, "m/s", "mean speed"),
    "azimuth_deg": Field("azimuth_deg", "float", 0.0, -1e4, 1e4, "deg", "azimuth from East towards North"),
    "polar_deg": Field("polar_deg", "float", 90.0, -1e4, 1e4, "deg", "polar angle from +Z"),
    "t_on": Field("t_on", "float", 0.0, -1e4, 1e4, "s", "onset time"),
}
SINE_TERM = Field("sine", "float", 0.0, -1e4, 1e4, "", "amplitude, omega (rad/s) or phase (rad)")


def _law(d, base: FluidLaw, where: str) -> FluidLaw:
    if not isinstance(d, dict):
        raise ConfigError(f"{where} must be a mapping")
    allowed = set(LAW_FIELDS) | {"speed_sines", "azimuth_sines"}
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{where}: unknown key '{k}' (known: {', '.join(sorted(allowed))})")
    kw: dict[str, Any] = {k: f.check(d[k], f"{where}.{k}") for k, f in LAW_FIELDS.items() if k in d}
    for k in ("speed_sines", "azimuth_sines"):
        if k in d:
            rows = d[k] or []
            if not isinstance(rows, list) or len(rows) > 3 or any(
                    not isinstance(r, (list, tuple)) or len(r) != 3 for r in rows):
                raise ConfigError(f"{where}.{k} must be a list of at most 3 [amplitude, omega, phase]")
            kw[k] = tuple(tuple(SINE_TERM.check(x, f"{where}.{k}[{i}][{j}]") for j, x in enumerate(r))
                          for i, r in enumerate(rows))
    return replace(base, **kw)


BANK_DEG = Field("bank_deg", "float", 90.0, 1.0, 90.0, "deg", "bank angle from the horizontal (90 = vertical)")


def bank_cot(bank_deg: float) -> float:
    """Run per rise of a bank (cot of its angle; exactly 0 for a vertical wall)."""
    return 0.0 if bank_deg >= 90.0 else 1.0 / math.tan(math.radians(bank_deg))


class WaterTable(NamedTuple):
    """The water bodies as the kernels read them (one argument: ``wpoly, wstart, wsurf, wtab = water``):
    every waterline polygon's points (n, 2) one after the other, where each body's points start
    (bodies + 1, the last is n), the bodies' surface heights (m, ENU) and the water-body table
    (``layout.WB`` rows: bottom, bank, bounding and inner boxes)."""

    poly: np.ndarray
    start: np.ndarray
    surf: np.ndarray
    tab: np.ndarray


def _pack_water(water: Sequence[WaterBody], ground_z: float = 0.0):
    pts = [pt for w in water for pt in w.polygon]
    poly = np.array(pts, dtype=np.float64).reshape(-1, 2) if pts else np.zeros((0, 2))
    start = np.zeros(len(water) + 1, dtype=np.int64)
    for i, w in enumerate(water):
        start[i + 1] = start[i] + len(w.polygon)
    surf = np.array([w.surface_z for w in water], dtype=np.float64)
    tab = np.zeros((len(water), Lx.WB.SIZE))
    for i, w in enumerate(water):
        cot = bank_cot(w.bank_deg)
        xs, ys = [q[0] for q in w.polygon], [q[1] for q in w.polygon]
        grow = max(0.0, ground_z - w.surface_z) * cot + BANK_MARGIN
        tab[i, Lx.WB.BOT] = w.bottom_z
        tab[i, Lx.WB.COT] = cot
        tab[i, Lx.WB.X0], tab[i, Lx.WB.X1] = min(xs) - grow, max(xs) + grow
        tab[i, Lx.WB.Y0], tab[i, Lx.WB.Y1] = min(ys) - grow, max(ys) + grow
        reach = max(0.0, w.surface_z - w.bottom_z) * cot + BANK_MARGIN
        for j, box in enumerate(_inner_boxes(w.polygon, reach)):
            tab[i, Lx.WB.IBOX + 4 * j:Lx.WB.IBOX + 4 * j + 4] = box
    return WaterTable(poly, start, surf, tab)


def _widest(lo: float, hi: float, fits) -> tuple[float, float]:
    """Bisect the scale f in [0, 1] of [lo, hi] about its centre for the largest interval that ``fits``
    (an empty interval, (1, -1), if not even its centre does)."""
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    if not fits(c, c):
        return 1.0, -1.0
    a, b = 0.0, 1.0
    for _ in range(16):
        m = 0.5 * (a + b)
        a, b = (m, b) if fits(c - m * h, c + m * h) else (a, m)
    return c - a * h, c + a * h


def _inner_boxes(polygon, margin: float) -> list[tuple[float, float, float, float]]:
    """``layout.N_INNER`` boxes (x0, x1, y0, y1) inside the polygon and at least ``margin`` (m) from its
    edges, where the ground is the flat bottom and the kernels skip the shore's geometry: the largest
    box about the bounding box's centre, then ``N_INNER - 1`` horizontal strips across the polygon's
    height, each as wide as it fits about the middle of its widest chord (empty ones: x0 > x1)."""
    poly = np.ascontiguousarray(as_polygon(polygon), dtype=np.float64)
    ys = poly[:, 1]
    empty = (1.0, -1.0, 1.0, -1.0)
    boxes = [_inner_box(poly, margin)]
    n = Lx.N_INNER - 1
    y_lo, y_hi = ys.min() + margin, ys.max() - margin
    for k in range(n):
        ya = y_lo + (y_hi - y_lo) * k / n
        yb = y_lo + (y_hi - y_lo) * (k + 1) / n
        ym = 0.5 * (ya + yb)
        chords = _chords(poly, ym)
        if not chords or yb <= ya:
            boxes.append(empty)
            continue
        xa, xb = max(chords, key=lambda c: c[1] - c[0])
        x0, x1 = _widest(xa, xb, lambda a, b: box_clear(a, b, ya, yb, margin, poly, 0, len(poly)))
        boxes.append((x0, x1, ya, yb) if x0 <= x1 else empty)
    return boxes


def _chords(poly: np.ndarray, y: float) -> list[tuple[float, float]]:
    """The intervals of the horizontal line at ``y`` inside the polygon (even-odd crossings)."""
    xs = []
    m = len(poly)
    for i in range(m):
        (xa, ya), (xb, yb) = poly[i], poly[(i + 1) % m]
        if (ya <= y < yb) or (yb <= y < ya):
            xs.append(xa + (y - ya) * (xb - xa) / (yb - ya))
    xs.sort()
    return [(xs[i], xs[i + 1]) for i in range(0, len(xs) - 1, 2)]


def _inner_box(poly: np.ndarray, margin: float) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1): a box about the polygon's bounding-box centre, inside it and at least ``margin``
    (m) from its edges (:func:`physics.terrain.box_clear`), as large as a bisection on its scale finds
    (an empty box, x0 > x1, if none)."""
    xs, ys = poly[:, 0], poly[:, 1]
    cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
    hx, hy = 0.5 * (xs.max() - xs.min()), 0.5 * (ys.max() - ys.min())

    def fits(f: float) -> bool:
        return box_clear(cx - f * hx, cx + f * hx, cy - f * hy, cy + f * hy, margin, poly, 0, len(poly))

    if not fits(0.0):
        return 1.0, -1.0, 1.0, -1.0
    lo, hi = 0.0, 1.0
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return cx - lo * hx, cx + lo * hx, cy - lo * hy, cy + lo * hy


def box_water(x0: float, x1: float, y0: float, y1: float, surface_z: float, bottom_z: float,
              name: str = "pool", bank_deg: float = 90.0) -> WaterBody:
    """A rectangular water body (waterline x0..x1, y0..y1 in local ENU, m)."""
    return WaterBody(name, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)), surface_z, bottom_z, bank_deg)
