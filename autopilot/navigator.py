"""Target shaping: a kinematic position target that moves towards a goal with speed and
acceleration limits (the role of ArduCopter's WPNAV/position-control shaping), then an input shaper
that removes the slung canister's swing from that target's horizontal motion.

1. :func:`shaper_step` moves the target (``pos``, ``vel``) towards its goal within the speed and
   acceleration limits, so legs start and stop smoothly.
2. :func:`input_shape` convolves the target's horizontal motion with a ZV or ZVD input shaper
   (Singer & Seering 1990) at the canister's pendulum frequency: the reference (``ref``, ``ref_vel``)
   is sum_i A_i target(t - t_i), impulses at 0, T_d/2 (ZV: 1/2, 1/2) and 0, T_d/2, T_d (ZVD: 1/4,
   1/2, 1/4, zero damping), T_d the damped pendulum period. Each acceleration change of the target then
   excites the pendulum in parts that cancel (in the linear model: exactly; ZVD also for frequency
   errors of about +-20 %). The frequency is the cart-pendulum's, w^2 = g/L (1 + m/M)
   (:func:`pendulum_omega`), from what the autopilot knows: L = cable length + attachment offset, M the
   frame's mass, m the hanging mass it estimates (canister + water: re-tuned every tick as it fills).
   The vertical axis is not shaped (the pendulum does not swing from vertical motion; shaping it would
   only delay climbs and landings). The shaper costs a delay of at most T_d (about 1.1 s); the phase
   logic judges the shaped reference (:meth:`TargetShaper.at_goal`).

The controller tracks ``ref`` with ``ref_vel`` as feed-forward. Pure; time is the ``dt`` passed in. Both
updates run at the control rate inside the control loop's kernel (:mod:`autopilot.loop`) over one flat
vector (layout ``SH`` of :mod:`autopilot.layout`) that also holds the ring buffer of the target's
horizontal history (x, y, vx, vy per control tick) the convolution reads, interpolating linearly
between ticks. A change of the shaper (``SWING_SHAPE``) takes effect once the history is still (the
target at rest for the history's length, or since a reset), so the reference never jumps.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from autopilot.layout import SH
from physics.jit import kernel


@kernel
def shaper_step(s, dt, v_xy, v_up, v_dn, a_xy, a_z):
    """Advance the shaper ``s`` (layout SH) by ``dt`` s towards its goal (MODE 0) or velocity goal
    (MODE 1) within the speed limits ``v_xy``, ``v_up``, ``v_dn`` (m/s) and accelerations ``a_xy``,
    ``a_z`` (m/s^2)."""
    des0 = 0.0
    des1 = 0.0
    des2 = 0.0
    if s[SH.MODE] > 0.5:
        des0 = s[SH.VGOAL]
        des1 = s[SH.VGOAL + 1]
        des2 = s[SH.VGOAL + 2]
        hx = math.sqrt(des0 * des0 + des1 * des1)
        if hx > v_xy > 0:
            des0 *= v_xy / hx
            des1 *= v_xy / hx
        des2 = min(max(des2, -v_dn), v_up)
    else:
        ex = s[SH.GOAL] - s[SH.POS]
        ey = s[SH.GOAL + 1] - s[SH.POS + 1]
        ez = s[SH.GOAL + 2] - s[SH.POS + 2]
        dh = math.sqrt(ex * ex + ey * ey)
        tdt = max(dt, 1e-6)
        # speed that still allows stopping at the goal: sqrt(2 a d), capped; linear near the goal
        sh = min(v_xy, math.sqrt(2.0 * a_xy * dh), 2.0 * dh / tdt * 0.5)
        if dh > 1e-9:
            des0 = sh * ex / dh
            des1 = sh * ey / dh
        dz = abs(ez)
        sz = min(v_up if ez > 0 else v_dn, math.sqrt(2.0 * a_z * dz), dz / tdt * 0.5)
        if dz > 1e-9:
            des2 = sz if ez >= 0 else -sz
    # acceleration limits
    dvx = des0 - s[SH.VEL]
    dvy = des1 - s[SH.VEL + 1]
    dvh = math.sqrt(dvx * dvx + dvy * dvy)
    lim = a_xy * dt
    if dvh > lim:
        dvx *= lim / dvh
        dvy *= lim / dvh
    dvz = min(max(des2 - s[SH.VEL + 2], -a_z * dt), a_z * dt)
    s[SH.VEL] += dvx
    s[SH.VEL + 1] += dvy
    s[SH.VEL + 2] += dvz
    for i in range(3):
        s[SH.POS + i] += s[SH.VEL + i] * dt
    if s[SH.MODE] < 0.5:
        # snap when within one step of the goal (no limit cycle around it)
        d2 = 0.0
        for i in range(3):
            d2 += (s[SH.POS + i] - s[SH.GOAL + i]) ** 2
        v2 = s[SH.VEL] ** 2 + s[SH.VEL + 1] ** 2 + s[SH.VEL + 2] ** 2
        if math.sqrt(d2) < 1e-3 and math.sqrt(v2) < a_xy * dt * 2:
            for i in range(3):
                s[SH.POS + i] = s[SH.GOAL + i]
                s[SH.VEL + i] = 0.0


TWO_PI = 2.0 * math.pi
STILL_TOL = 1e-9        # m, m/s: the target's horizontal history counts as still within this
SHAPES = {0: "off", 1: "ZV", 2: "ZVD"}


@kernel
def pendulum_omega(length, g, m_quad, m_load):
    """rad/s, the undamped swing frequency of a load of ``m_load`` kg (negative: 0) on a pendulum of
    ``length`` m below a free body of ``m_quad`` kg (the cart-pendulum): w^2 = g/L (1 + m/M)."""
    m = m_load if m_load > 0.0 else 0.0
    return math.sqrt(g / length * (1.0 + m / m_quad))


@kernel
def impulses(kind, omega, zeta):
    """(T_d, A0, A1, A2): the damped period T_d = 2 pi / (omega sqrt(1 - zeta^2)) (s) and the
    amplitudes of the impulses at 0, T_d/2, T_d (Singer & Seering) for ``omega`` (rad/s) and the damping
    ratio ``zeta``: ZV (``kind`` 1) 1/(1+K), K/(1+K), 0; ZVD (2) 1/D, 2K/D, K^2/D with D = (1+K)^2,
    K = exp(-zeta pi / sqrt(1 - zeta^2)); any other kind the identity 1, 0, 0. They sum to 1."""
    r = math.sqrt(1.0 - zeta * zeta)
    period = TWO_PI / (omega * r)
    k = math.exp(-zeta * math.pi / r)
    if kind == 1:
        return period, 1.0 / (1.0 + k), k / (1.0 + k), 0.0
    if kind == 2:
        d = (1.0 + k) * (1.0 + k)
        return period, 1.0 / d, 2.0 * k / d, k * k / d
    return period, 1.0, 0.0, 0.0


@kernel
def _add_delayed(s, age, amp, dt, h, n, cap):
    """Add ``amp`` times the target's horizontal (x, y, vx, vy) ``age`` s ago (linear interpolation
    between the ring's ticks ``dt`` apart; beyond the ``n`` samples held: the oldest) to REF/REF_VEL."""
    q = age / dt
    i = int(q)
    f = q - i
    if i >= n - 1:
        i = n - 1
        f = 0.0
    a = SH.HIST + 4 * ((h - i + cap) % cap)
    b = SH.HIST + 4 * ((h - i - 1 + cap) % cap)
    for j in range(4):
        x = s[a + j]
        if f > 0.0:
            x += f * (s[b + j] - x)
        if j < 2:
            s[SH.REF + j] += amp * x
        else:
            s[SH.REF_VEL + j - 2] += amp * x


@kernel
def input_shape(s, dt, g, m_quad, m_load):
    """One control tick (``dt`` s) of the input shaper over the shaper vector ``s`` (layout SH), after
    :func:`shaper_step`: the target's horizontal (x, y, vx, vy) into the ring; the wanted shaper
    (``WANT``) adopted if the history is still; the reference ``REF``/``REF_VEL`` = the impulses of
    :func:`impulses` at the pendulum frequency :func:`pendulum_omega` (``LEN``, ``g`` m/s^2, the quad's
    ``m_quad`` and the hanging ``m_load`` kg, ``ZETA``) over the history (x, y); z is the target's."""
    cap = int(s[SH.HCAP])
    n = int(s[SH.FILLED])
    h = int(s[SH.HEAD])
    o = SH.HIST + 4 * h
    moved = (abs(s[SH.POS] - s[o]) > STILL_TOL or abs(s[SH.POS + 1] - s[o + 1]) > STILL_TOL
             or abs(s[SH.VEL] - s[o + 2]) > STILL_TOL or abs(s[SH.VEL + 1] - s[o + 3]) > STILL_TOL)
    h = (h + 1) % cap
    o = SH.HIST + 4 * h
    s[o] = s[SH.POS]
    s[o + 1] = s[SH.POS + 1]
    s[o + 2] = s[SH.VEL]
    s[o + 3] = s[SH.VEL + 1]
    if n < cap:
        n += 1
    s[SH.HEAD] = h
    s[SH.FILLED] = n
    s[SH.STILL] = 0.0 if moved else s[SH.STILL] + 1.0
    if s[SH.WANT] != s[SH.KIND] and s[SH.STILL] >= n - 1:
        s[SH.KIND] = s[SH.WANT]
    s[SH.REF + 2] = s[SH.POS + 2]
    s[SH.REF_VEL + 2] = s[SH.VEL + 2]
    kind = int(s[SH.KIND])
    if kind == 0 or s[SH.LEN] <= 0.0:
        s[SH.PERIOD] = 0.0
        for j in range(2):
            s[SH.REF + j] = s[SH.POS + j]
            s[SH.REF_VEL + j] = s[SH.VEL + j]
        return
    period, a0, a1, a2 = impulses(kind, pendulum_omega(s[SH.LEN], g, m_quad, m_load), s[SH.ZETA])
    s[SH.PERIOD] = period
    for j in range(2):
        s[SH.REF + j] = 0.0
        s[SH.REF_VEL + j] = 0.0
    _add_delayed(s, 0.0, a0, dt, h, n, cap)
    _add_delayed(s, 0.5 * period, a1, dt, h, n, cap)
    if a2 != 0.0:
        _add_delayed(s, period, a2, dt, h, n, cap)


def history_capacity(length: float, g: float, dt: float, zeta: float = 0.0) -> int:
    """Ring samples that hold the longest history the shaper reads: the damped period of the lightest
    load (m = 0: the lowest frequency, sqrt(g/L)) at ``dt`` s per sample, plus two; 1 for no pendulum."""
    if length <= 0.0:
        return 1
    period = TWO_PI / (math.sqrt(g / length) * math.sqrt(1.0 - zeta * zeta))
    return int(math.ceil(period / dt)) + 2


class TargetShaper:
    """The target and its input shaper in one vector (``vector``, layout SH + the ring). ``pos``,
    ``vel`` and ``goal`` are length-3 views of the target (assignable by item), ``ref`` / ``ref_vel``
    of the shaped reference the controller tracks; the control loop advances both.

    ``length`` (m, cable + attachment offset; 0: no shaping possible), ``g`` (m/s^2), ``dt`` (s, the
    control period) and ``zeta`` (the pendulum's damping ratio the impulses are designed for) size the
    ring (:func:`history_capacity`) for ``longest`` (m, default ``length``: the longest pendulum
    :meth:`set_length` will give, a winch's drum paid out); ``kind`` is the shaper asked for (0 off, 1 ZV,
    2 ZVD)."""

    def __init__(self, pos=(0.0, 0.0, 0.0), *, length: float = 0.0, g: float = 9.8, dt: float = 0.002,
                 zeta: float = 0.0, kind: int = 0, longest: float | None = None):
        longest = length if longest is None else longest
        for name, value, ok in (("length", length, length >= 0.0), ("g", g, g > 0.0), ("dt", dt, dt > 0.0),
                                ("zeta", zeta, 0.0 <= zeta < 1.0), ("longest", longest, longest >= length)):
            if not (math.isfinite(value) and ok):
                raise ValueError(f"target shaper: {name} {value!r} must be finite and "
                                 + {"length": ">= 0 m", "g": "> 0 m/s^2", "dt": "> 0 s",
                                    "zeta": "in [0, 1)", "longest": f">= the length {length!r} m"}[name])
        cap = history_capacity(longest, g, dt, zeta)
        self.vector = np.zeros(SH.SIZE + 4 * (cap - 1))
        self.vector[SH.HCAP] = cap
        self.vector[SH.LEN] = length
        self.vector[SH.ZETA] = zeta
        self.request(kind)
        self.reset(pos)

    # views (item assignment writes through); assigning a whole sequence copies into the view
    @property
    def pos(self):
        return self.vector[SH.POS:SH.POS + 3]

    @pos.setter
    def pos(self, v):
        self.vector[SH.POS:SH.POS + 3] = v

    @property
    def vel(self):
        return self.vector[SH.VEL:SH.VEL + 3]

    @vel.setter
    def vel(self, v):
        self.vector[SH.VEL:SH.VEL + 3] = v

    @property
    def goal(self):
        return self.vector[SH.GOAL:SH.GOAL + 3]

    @property
    def vel_goal(self):
        return self.vector[SH.VGOAL:SH.VGOAL + 3].copy() if self.vector[SH.MODE] > 0.5 else None

    @property
    def ref(self):
        """m, ENU: the shaped reference (a view; the loop writes it every tick)."""
        return self.vector[SH.REF:SH.REF + 3]

    @property
    def ref_vel(self):
        """m/s, ENU: the shaped reference's velocity (a view)."""
        return self.vector[SH.REF_VEL:SH.REF_VEL + 3]

    @property
    def kind(self) -> int:
        """The shaper in force (0 off, 1 ZV, 2 ZVD)."""
        return int(self.vector[SH.KIND])

    @property
    def period(self) -> float:
        """s, the damped pendulum period the last tick's impulses used (0: not shaping)."""
        return float(self.vector[SH.PERIOD])

    @property
    def length(self) -> float:
        """m, the pendulum length the shaper's frequency is computed for (cable + attachment offset)."""
        return float(self.vector[SH.LEN])

    def set_length(self, length: float) -> None:
        """Re-tune to a pendulum of ``length`` m (cable + attachment offset: a winch's line paid out or
        reeled in); from the next tick on. A pendulum longer than the ring was sized for (``longest``)
        reads the oldest sample it holds for the later impulses (no error: a shorter delay)."""
        self.vector[SH.LEN] = length

    @property
    def capacity(self) -> int:
        """Samples of history the ring holds."""
        return int(self.vector[SH.HCAP])

    def request(self, kind: int) -> None:
        """Ask for the shaper ``kind`` (0 off, 1 ZV, 2 ZVD: ``SWING_SHAPE``); it takes effect when the
        history is still (at once after a reset)."""
        if kind not in SHAPES:
            raise ValueError(f"target shaper: kind {kind!r} must be one of {sorted(SHAPES)} ({', '.join(SHAPES.values())})")
        self.vector[SH.WANT] = float(kind)

    def reset(self, pos, vel=(0.0, 0.0, 0.0)) -> None:
        """Start over at ``pos`` (m) with ``vel`` (m/s): the goal there, the history forgotten (the
        reference starts at the target, without shaping the jump), the wanted shaper in force."""
        s = self.vector
        s[SH.POS:SH.POS + 3] = pos
        s[SH.VEL:SH.VEL + 3] = vel
        s[SH.GOAL:SH.GOAL + 3] = pos
        s[SH.MODE] = 0.0
        s[SH.REF:SH.REF + 3] = s[SH.POS:SH.POS + 3]
        s[SH.REF_VEL:SH.REF_VEL + 3] = s[SH.VEL:SH.VEL + 3]
        s[SH.HEAD] = 0.0
        s[SH.FILLED] = 1.0
        s[SH.STILL] = 0.0
        s[SH.HIST:SH.HIST + 4] = (s[SH.POS], s[SH.POS + 1], s[SH.VEL], s[SH.VEL + 1])
        s[SH.KIND] = s[SH.WANT]

    def set_goal(self, goal) -> None:
        self.vector[SH.GOAL:SH.GOAL + 3] = [float(v) for v in goal]
        self.vector[SH.MODE] = 0.0

    def set_velocity(self, vel) -> None:
        self.vector[SH.VGOAL:SH.VGOAL + 3] = [float(v) for v in vel]
        self.vector[SH.MODE] = 1.0

    def at_goal(self, tol: float = 0.05) -> bool:
        """The target and the shaped reference have both arrived at the goal (within ``tol`` m) and
        stopped (below 0.05 m/s)."""
        s = self.vector
        goal = s[SH.GOAL:SH.GOAL + 3]
        return (s[SH.MODE] < 0.5 and math.dist(s[SH.POS:SH.POS + 3], goal) < tol
                and math.hypot(s[SH.VEL], s[SH.VEL + 1], s[SH.VEL + 2]) < 0.05
                and math.dist(s[SH.REF:SH.REF + 3], goal) < tol
                and math.hypot(s[SH.REF_VEL], s[SH.REF_VEL + 1], s[SH.REF_VEL + 2]) < 0.05)

    def update(self, dt: float, v_xy: float, v_up: float, v_dn: float, a_xy: float, a_z: float = 2.0) -> None:
        """Move the target one step (:func:`shaper_step`; the loop's kernel does this every tick)."""
        shaper_step(self.vector, float(dt), float(v_xy), float(v_up), float(v_dn), float(a_xy), float(a_z))

    def shape(self, dt: float, g: float, m_quad: float, m_load: float) -> None:
        """One tick of the input shaper (:func:`input_shape`; the loop's kernel does this every tick)."""
        input_shape(self.vector, float(dt), float(g), float(m_quad), float(m_load))
