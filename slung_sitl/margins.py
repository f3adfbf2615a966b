"""``slung-sitl margins``: gain, phase and delay margins of every loop of every controller, from the
linearised closed loop (python-control).

The linear models are taken from the code that flies, not from a model of it:

* the **plant** is the physics' RK4 step (``physics.integrator.rk4_steps``, the control period's physics
  steps under held voltages) linearised by central differences about the hover trim, in calm air:
  quad position, velocity, Euler angles, body rates, the four rotor speeds (so the 44 ms motor lag is
  in the loop) and the hanging load's offset from the attachment point and its rate (horizontal only
  on the rigid cable, whose constraint keeps the vertical one; all three on the elastic one); input the
  four motor voltages. Two plants (``PLANTS``): ``flown``, the plant the emulator flies (the
  configuration's ``plant:`` section at its ``sim.physics_hz``; the embedded default unless
  ``--config`` names a file: rotor inflow, gyroscopic inertia, rotor drag, the elastic cable ...), and
  ``seed``, ``PlantParams.from_seed()`` at 1 kHz (the chapter-4 experiments' plant);
* the **sensors** are ideal plus a latency of ``latency`` control ticks (a pure delay on the whole
  estimate, as ``autopilot.control.sensors`` does it);
* the **controller** is its own numba step kernel (``autopilot.control.table``) linearised the same
  way about its steady state at the trim: the states it declares dynamic (``LINEAR_STATE``), the
  estimate's position, velocity, angles and rates in, the voltages out. Its observers, motor model,
  integrators, rate limits (inactive at hover) and feed-forward paths are all in it.

Loops are broken one at a time with all the others closed (loop-at-a-time margins): at the plant's
input in the channels U1 (``Z``), U2 (``roll``), U3 (``pitch``), U4 (``yaw``) -- the voltages mapped
by the linearised mixer and motor inverse -- and at the position measurements (``X``, ``Y``: the
outer loops). For each: the gain margin (dB; the smallest factor that destabilises), the phase margin
(deg, at the gain crossover with the smallest delay margin) and the **delay margin** (ms: the
extra pure delay the loop tolerates, the minimum of PM_i / w_i over all gain crossovers). Discrete
time at the control rate (500 Hz), so the zero-order hold and the sampling are in.

    slung-sitl margins [--controller pid,adrc,lqr] [--latency 0,1,5] [--fill empty,full] [--swing 0,1]
                       [--plant flown,seed] [--length 0.25,5,10] [--config FILE] [--markdown FILE]

``--swing``: the vehicle's anti-swing term (``SWING_DAMP``, 1/s) in the loop: a slow attitude loop
turns it into positive feedback at the pendulum frequency, so it is part of what is checked.
``--length``: the cable's length (m; default the configuration's ``cable.length``): the plant is linearised
with the canister hanging that far below the attachment point (a winch braked there), the controllers as
the vehicle flies them at that length (:func:`operating_point`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import control
import numpy as np

from autopilot.control import SensorConfig, Sensors, Setpoint, make_controller, table
from autopilot.control.common import mixer_inverse, motor_voltage
from autopilot.layout import SP, E
from physics import Environment, Plant, PlantParams, rotation_matrix
from physics.params import SPEC
from physics.integrator import rk4_steps
from physics import layout as Lx
from physics.state import State

CONTROL_HZ = 500.0
LOOPS = ("Z", "roll", "pitch", "yaw", "X", "Y")
_U_LOOPS = {"Z": 0, "roll": 1, "pitch": 2, "yaw": 3}
_Y_LOOPS = {"X": 0, "Y": 1}
N_Y = 18                       # measured: pos, vel, euler, omega, the load's offset and its rate
REQUIRED_PM = 30.0             # deg, every loop of every default tuning (docs/control.md)
REQUIRED_DM = 0.020            # s
SWINGS = (0.0,)                # 1/s: the anti-swing gains every default tuning is checked with (SWING_DAMP's
                               # default 0; with 1/s the PID and PD-ADRC loops are unstable, docs/control.md)
HOME = (0.0, 0.0, 2.0)
PLANTS = ("flown", "seed")     # the plant the emulator flies (its configuration's) and the seed's
SEED_PHYSICS_HZ = 1000         # the seed plant's step (PlantParams.from_seed(): the experiments' 1 kHz)
CABLE_LENGTH_RANGE = next((f.min, f.max) for f in SPEC if f.name == "cable.length")   # m, --length's range


def hover_point(length: float) -> tuple:
    """m, ENU: where the models hover with a cable of ``length`` m: :data:`HOME` (2 m up), raised so that
    the canister hangs at least 1.5 m above the ground (no contact in the linearisation)."""
    return (HOME[0], HOME[1], max(HOME[2], length + 1.6))


@dataclass
class OperatingPoint:
    """The hover trim the models are linearised about."""
    params: PlantParams
    plant: Plant
    x0: np.ndarray           # full plant state (physics.layout.X)
    v0: np.ndarray           # trim voltages
    fill: float              # m^3 of water in the canister
    name: str = "seed"       # "flown" or "seed" (PLANTS)

    @property
    def home(self) -> np.ndarray:
        """m, ENU: the trim's position (the set-point held)."""
        return self.x0[Lx.X.POS:Lx.X.POS + 3].copy()

    @property
    def n_x(self) -> int:
        """Size of the reduced state (:func:`linear_plant`): the elastic cable adds the load's vertical
        offset and its rate."""
        return N_X + (2 if self.params.cable_elastic else 0)


def flown_params(config_path=None) -> PlantParams:
    """The plant the emulator flies: the configuration's (``config_path``, else the embedded default's)
    ``plant:`` section, at its ``sim.physics_hz`` step (as ``autopilot.sitl.build_vehicle`` builds it)."""
    from autopilot import config as cfgmod        # (slung_sitl may read the autopilot's configuration)
    return cfgmod.load(config_path).plant


def plant_params(plant: str = "flown", config_path=None) -> PlantParams:
    """``PlantParams`` of one of :data:`PLANTS`."""
    if plant == "flown":
        return flown_params(config_path)
    if plant == "seed":
        return PlantParams.from_seed()
    raise ValueError(f"plant {plant!r}: one of {', '.join(PLANTS)}")


def with_length(p: PlantParams, length: float | None) -> PlantParams:
    """``p`` with the cable ``length`` m long (None: as it is), as a winch braked there leaves it: the
    length within the ``cable.length`` row's range (ValueError otherwise); with a drum, within its ends."""
    if length is None:
        return p
    lo, hi = CABLE_LENGTH_RANGE
    if not (math.isfinite(length) and lo <= length <= hi):
        raise ValueError(f"cable length {length!r} m: from {lo:g} to {hi:g} m (cable.length's range)")
    if p.winch_enabled and not (p.winch_min_length <= length <= p.winch_max_length):
        raise ValueError(f"cable length {length:g} m: beyond the winch's drum ({p.winch_min_length:g}.."
                         f"{p.winch_max_length:g} m)")
    return replace(p, cable_length=float(length))


def operating_point(fill: str = "empty", plant: str = "seed", params: PlantParams | None = None,
                    length: float | None = None) -> OperatingPoint:
    """Calm-air hover at 2 m with the canister ``empty`` (0.1 kg) or ``full`` (0.617 kg), of the plant
    ``plant`` (:data:`PLANTS`; ``params``: its parameters, e.g. :func:`plant_params` of a config) with the
    cable ``length`` m long (None: the parameters'; :func:`with_length`), at :func:`hover_point` (2 m, or
    higher so that the canister hangs 1.5 m or more above the ground)."""
    if fill not in ("empty", "full"):
        raise ValueError(f"fill {fill!r}: 'empty' or 'full'")
    p = with_length(params if params is not None else plant_params(plant), length)
    pl = Plant(p, Environment())
    vol = p.canister_volume if fill == "full" else 0.0
    s0, v0 = pl.trim_hover(hover_point(p.cable_length), fill_volume=vol)
    return OperatingPoint(p, pl, s0.as_array().copy(), np.asarray(v0, dtype=float), vol, plant)


# ---- the plant ----------------------------------------------------------------------------------
# reduced state: quad pos, vel, euler, omega (12), rotor speeds (4), load offset a, b and rates (4);
# on the elastic cable the offset and its rate in all three axes (22)
N_X = 20


def _attach(x, r_pen):
    R = rotation_matrix(*x[Lx.X.EUL:Lx.X.EUL + 3])
    sB = np.array([0.0, 0.0, -r_pen])
    w = x[Lx.X.OMG:Lx.X.OMG + 3]
    return x[Lx.X.POS:Lx.X.POS + 3] + R @ sB, x[Lx.X.VEL:Lx.X.VEL + 3] + R @ np.cross(w, sB)


def _embed(z, op: OperatingPoint):
    """Full plant state of the reduced state ``z`` (the load on the taut cable)."""
    x = op.x0.copy()
    x[0:16] = z[0:16]
    L, r_pen = op.params.cable_length, op.params.cable_r_pen
    ap, av = _attach(x, r_pen)
    if op.params.cable_elastic:
        x[Lx.X.LPOS:Lx.X.LPOS + 3] = ap + z[16:19]
        x[Lx.X.LVEL:Lx.X.LVEL + 3] = av + z[19:22]
        return x
    a, b, da, db = z[16:20]
    zeta = -math.sqrt(L * L - a * a - b * b)
    x[Lx.X.LPOS:Lx.X.LPOS + 3] = ap + np.array([a, b, zeta])
    x[Lx.X.LVEL:Lx.X.LVEL + 3] = av + np.array([da, db, -(a * da + b * db) / zeta])
    return x


def _reduce(x, op: OperatingPoint):
    z = np.empty(op.n_x)
    z[0:16] = x[0:16]
    ap, av = _attach(x, op.params.cable_r_pen)
    rel, vrel = x[Lx.X.LPOS:Lx.X.LPOS + 3] - ap, x[Lx.X.LVEL:Lx.X.LVEL + 3] - av
    if op.params.cable_elastic:
        z[16:19], z[19:22] = rel, vrel
    else:
        z[16:20] = rel[0], rel[1], vrel[0], vrel[1]
    return z


def linear_plant(op: OperatingPoint, dt: float = 1.0 / CONTROL_HZ):
    """(A, B, C) of one control period of the plant about ``op``: z+ = A z + B dV, y = C z (y: the
    estimate's pos, vel, euler, omega and the load's offset from the attachment point and its rate
    (``LREL``, ``LVREL``; on the rigid cable the vertical parts are 0 to first order); z the reduced
    state above)."""
    plant = op.plant
    n = int(round(dt / plant.dt))
    if n < 1 or not math.isclose(n * plant.dt, dt, rel_tol=1e-9):
        raise ValueError(f"the control period {dt} s is not a whole number of the plant's {plant.dt} s steps")
    N = op.n_x
    pv = plant.kernel_vectors
    xb, aux = np.zeros(Lx.X.SIZE), np.zeros(Lx.AUX.SIZE)
    noise = np.zeros(3)
    z0 = _reduce(op.x0, op)

    def f(z, V):
        rk4_steps(0.0, _embed(z, op), V, plant.dt, n, *pv, noise, xb, aux)
        return _reduce(xb, op)
    A, B = np.zeros((N, N)), np.zeros((N, 4))
    for j in range(N):
        h = 1e-6 * (1.0 + abs(z0[j]))
        e = np.zeros(N)
        e[j] = h
        A[:, j] = (f(z0 + e, op.v0) - f(z0 - e, op.v0)) / (2 * h)
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-5
        B[:, j] = (f(z0, op.v0 + e) - f(z0, op.v0 - e)) / 2e-5
    C = np.zeros((N_Y, N))
    C[0:12, 0:12] = np.eye(12)
    if op.params.cable_elastic:
        C[12:18, 16:22] = np.eye(6)                                    # LREL, LVREL
    else:
        C[12, 16], C[13, 17], C[15, 18], C[16, 19] = 1.0, 1.0, 1.0, 1.0     # LREL x, y; LVREL x, y
    return A, B, C


def voltage_map(op: OperatingPoint, ctrl) -> np.ndarray:
    """dV/dU (4 x 4) of the controllers' output stage (mixer (1.21) and steady-state motor inverse)
    at the trim: the map between the channels U1..U4 and the motor voltages."""
    G = ctrl.G
    m_tot = op.params.vehicle_mass + op.params.canister_mass + op.params.water_density * op.fill
    U0 = np.array([m_tot * op.params.vehicle_gravity, 0.0, 0.0, 0.0])

    def volts(U):
        w2 = mixer_inverse(G, *U)
        return np.array([motor_voltage(G, math.sqrt(w), 0.0) for w in w2])
    J = np.zeros((4, 4))
    for j in range(4):
        h = 1e-4 * (1.0 if j else 10.0)
        e = np.zeros(4)
        e[j] = h
        J[:, j] = (volts(U0 + e) - volts(U0 - e)) / (2 * h)
    return J


# ---- the controller -----------------------------------------------------------------------------
def linear_controller(kind, op: OperatingPoint, dt: float = 1.0 / CONTROL_HZ, swing: float = 0.0, **gains):
    """(A, B, C, D, ctrl) of controller ``kind``'s step kernel about its steady state at the trim
    (holding the trim position, yaw 0): s+ = A s + B dy, dV = C s + D dy over its ``LINEAR_STATE``.
    ``swing`` (1/s): the vehicle's anti-swing term in the loop (``SWING_DAMP``: the velocity set-point
    moves with the canister's velocity relative to the quad, as ``autopilot.loop`` does it)."""
    ctrl = make_controller(kind, **gains)
    ctrl.set_line_length(op.params.cable_length)        # as the vehicle flies it on a winch's line
    sens = Sensors(op.plant, SensorConfig.ideal())
    est0 = sens.measure(State(0.0, op.x0), op.v0).vector()
    sp = np.zeros(SP.SIZE)
    flags = Setpoint(pos=op.home, vel=np.zeros(3), acc=np.zeros(3), yaw=0.0).pack(sp)
    ctrl.prepare(dt)
    step = ctrl.step_kernel
    ctrl.reset_kernel(ctrl.S, ctrl.G, est0, np.zeros(4), False, ctrl.S, False)
    out = np.zeros(16)
    for _ in range(2000):                 # to its steady state at the fixed trim measurement
        step(ctrl.S, ctrl.G, est0, sp, flags, dt, out)
    S0 = ctrl.S.copy()
    idx = np.asarray(ctrl.linear_state(), dtype=np.int64)
    ns = len(idx)
    inp = np.r_[np.arange(E.POS, E.POS + 12), np.arange(E.LREL, E.LREL + 3), np.arange(E.LVREL, E.LVREL + 3)]

    r = op.params.cable_r_pen

    def f(S, est):
        S = S.copy()
        o = np.zeros(16)
        spv = sp
        if swing:
            # the load's velocity relative to the quad's CM (what the vehicle's anti-swing uses):
            # LVREL + the attachment point's own velocity R (w x s_B) ~ (-r q, r p)
            spv = sp.copy()
            spv[SP.VEL] = swing * (est[E.LVREL] - r * est[E.OMG + 1])
            spv[SP.VEL + 1] = swing * (est[E.LVREL + 1] + r * est[E.OMG])
        step(S, ctrl.G, est, spv, flags, dt, o)
        return S[idx], o[0:4].copy()
    A, B = np.zeros((ns, ns)), np.zeros((ns, N_Y))
    C, D = np.zeros((4, ns)), np.zeros((4, N_Y))
    for j in range(ns):
        h = 1e-6 * (1.0 + abs(S0[idx[j]]))
        Sp, Sm = S0.copy(), S0.copy()
        Sp[idx[j]] += h
        Sm[idx[j]] -= h
        (sp_, vp), (sm_, vm) = f(Sp, est0), f(Sm, est0)
        A[:, j], C[:, j] = (sp_ - sm_) / (2 * h), (vp - vm) / (2 * h)
    for j in range(N_Y):
        h = 1e-7
        ep, em = est0.copy(), est0.copy()
        ep[inp[j]] += h
        em[inp[j]] -= h
        (sp_, vp), (sm_, vm) = f(S0, ep), f(S0, em)
        B[:, j], D[:, j] = (sp_ - sm_) / (2 * h), (vp - vm) / (2 * h)
    return A, B, C, D, ctrl


# ---- the loop -----------------------------------------------------------------------------------
@dataclass
class LinearLoop:
    """The linear closed loop of one controller at one operating point and latency: ``G_u`` maps the
    plant's input channels U1..U4 to the controller's output channels (the loop's signal flow, sign
    included: connected, plant input = controller output), ``G_y`` the controller's measurements to
    the sensors' output (ditto); ``G_u0``, ``G_y0`` the same without the latency (which, a delay on
    every measurement, is the scalar factor z^-latency on both)."""
    kind: str
    latency: int
    G_u: control.StateSpace
    G_y: control.StateSpace
    G_u0: control.StateSpace
    G_y0: control.StateSpace

    def closed_loop_poles(self) -> np.ndarray:
        cl = control.feedback(self.G_u, np.eye(4), sign=1)
        return np.linalg.eigvals(cl.A)

    def stable(self) -> bool:
        return bool(np.max(np.abs(self.closed_loop_poles())) < 1.0 - 1e-9)

    def loop_gain(self, loop: str, omega: np.ndarray | None = None) -> control.FrequencyResponseData:
        """L(e^{jwT}) of ``loop`` broken (negative-feedback convention: the loop is 1 + L = 0) with the
        others closed, as frequency-response data on ``omega`` (default :func:`frequency_grid`):
        L = -(G_kk + G_ko (I - G_oo)^-1 G_ok) of the delayed MIMO response G = z^-latency G0."""
        if loop in _U_LOOPS:
            G0, k = self.G_u0, _U_LOOPS[loop]
        elif loop in _Y_LOOPS:
            G0, k = self.G_y0, _Y_LOOPS[loop]
        else:
            raise ValueError(f"unknown loop {loop!r} (known: {', '.join(LOOPS)})")
        dt = G0.dt
        w = frequency_grid(dt) if omega is None else omega
        R = np.asarray(control.frequency_response(G0, w).complex)          # (n, n, nw)
        R = R * np.exp(-1j * w * dt * self.latency)[None, None, :]
        n = R.shape[0]
        o = [i for i in range(n) if i != k]
        Lw = np.empty(len(w), dtype=complex)
        I = np.eye(n - 1)
        for i in range(len(w)):
            M = R[:, :, i]
            Lw[i] = -(M[k, k] + M[k, o] @ np.linalg.solve(I - M[np.ix_(o, o)], M[o, k]))
        return control.frd(Lw, w, dt=dt)


def build_loop(kind, op: OperatingPoint, latency: int = 1, plant_model=None, swing: float = 0.0,
               **gains) -> LinearLoop:
    """The linear loop of controller ``kind`` (gains: parameter overrides) at ``op`` with ``latency``
    ticks of sensor delay (``plant_model``: a precomputed :func:`linear_plant`) and the vehicle's
    anti-swing gain ``swing`` (1/s; 0: set-points as the experiments give them)."""
    dt = 1.0 / CONTROL_HZ
    A, B, C = plant_model if plant_model is not None else linear_plant(op, dt)
    Ac, Bc, Cc, Dc, ctrl = linear_controller(kind, op, dt, swing, **gains)
    Jv = voltage_map(op, ctrl)
    Jinv = np.linalg.inv(Jv)
    Cs = control.ss(Ac, Bc, Cc, Dc, dt)                          # y -> V
    Ju, Ji = control.ss([], [], [], Jv, dt), control.ss([], [], [], Jinv, dt)

    def loops(L):
        # plant + latency: the estimate delayed by L ticks (a shift register on the measured outputs)
        n, m = A.shape[0], N_Y * L
        Ad = np.zeros((n + m, n + m))
        Ad[:n, :n] = A
        Bd = np.zeros((n + m, 4))
        Bd[:n] = B
        Cd = np.zeros((N_Y, n + m))
        if L == 0:
            Cd[:, :n] = C
        else:
            Ad[n:n + N_Y, :n] = C
            for i in range(1, L):
                Ad[n + i * N_Y:n + (i + 1) * N_Y, n + (i - 1) * N_Y:n + i * N_Y] = np.eye(N_Y)
            Cd[:, n + (L - 1) * N_Y:] = np.eye(N_Y)
        P = control.ss(Ad, Bd, Cd, np.zeros((N_Y, 4)), dt)          # V -> y
        return control.series(Ju, P, Cs, Ji), control.series(Cs, P)
    G_u, G_y = loops(int(latency))
    G_u0, G_y0 = (G_u, G_y) if int(latency) == 0 else loops(0)
    return LinearLoop(table.TABLE[table.parse(kind)].name, int(latency), G_u, G_y, G_u0, G_y0)


def frequency_grid(dt: float = 1.0 / CONTROL_HZ, n: int = 1000) -> np.ndarray:
    """rad/s: a log grid from 0.01 rad/s to just below the Nyquist frequency pi/dt."""
    return np.logspace(-2, math.log10(0.999 * math.pi / dt), n)


def margins(L) -> dict:
    """{gm_db, pm_deg, dm_s, wc} of a loop gain (frequency-response data, or a state-space model whose
    response python-control computes on :func:`frequency_grid`), by python-control's
    ``stability_margins``: the gain margin (the smallest destabilising gain factor > 1, dB; inf if
    none), the phase margin at the gain crossover with the smallest delay margin, that delay margin (s;
    the phase lag left there / its frequency, minimised over every crossover) and that crossover
    frequency (rad/s)."""
    if isinstance(L, control.FrequencyResponseData):
        frd = L
    else:
        w = frequency_grid(L.dt)
        frd = control.frd(np.asarray(control.frequency_response(L, w).complex).reshape(-1), w, dt=L.dt)
    gm, pm, _sm, _wpc, wgc, _ws = control.stability_margins(frd, returnall=True)
    gm = np.atleast_1d(gm)
    gm_up = [g for g in gm if np.isfinite(g) and g > 1.0]
    gm_db = 20 * math.log10(min(gm_up)) if gm_up else math.inf
    best = (math.inf, math.nan, math.nan)
    for p_i, w_i in zip(np.atleast_1d(pm), np.atleast_1d(wgc)):
        if not (np.isfinite(p_i) and w_i > 0):
            continue
        dm = math.radians(p_i % 360.0) / w_i
        if dm < best[0]:
            best = (dm, float((p_i + 180.0) % 360.0 - 180.0), float(w_i))
    return {"gm_db": gm_db, "pm_deg": best[1], "dm_s": best[0], "wc": best[2]}


def table_rows(kinds=None, latencies=(0, 1, 5), fill: str = "empty", swing: float = 0.0, plant: str = "seed",
               params: PlantParams | None = None, length: float | None = None, **gains) -> list[dict]:
    """One row per (controller, latency, loop): closed loop stable, and the margins, on ``plant``
    (:data:`PLANTS`; ``params``: its parameters) with the cable ``length`` m long (None: the parameters')."""
    op = operating_point(fill, plant, params, length)
    pm_ = linear_plant(op)
    rows = []
    for kind in kinds or table.names():
        for lat in latencies:
            ll = build_loop(kind, op, lat, plant_model=pm_, swing=swing, **gains)
            st = ll.stable()
            for loop in LOOPS:
                m = margins(ll.loop_gain(loop)) if st else {"gm_db": math.nan, "pm_deg": math.nan,
                                                            "dm_s": math.nan, "wc": math.nan}
                rows.append({"plant": plant, "controller": ll.kind, "latency_ticks": lat,
                             "latency_ms": lat * 1000 / CONTROL_HZ, "fill": fill, "swing": swing, "loop": loop,
                             "length": op.params.cable_length,
                             "stable": st, **m})
    return rows


def onset_latency(kind, op: OperatingPoint, plant_model=None, max_ticks: int = 60, **gains) -> int:
    """The smallest sensor latency (whole control ticks) at which the linearised closed loop of
    controller ``kind`` is unstable (``max_ticks`` + 1 if none up to it): what a closed-loop latency
    sweep of the flying code finds (``tests/autopilot/test_control_margins.py``)."""
    pm_ = plant_model if plant_model is not None else linear_plant(op)
    lo, hi = 0, max_ticks + 1              # stable at lo (checked), unstable at hi (assumed)
    if not build_loop(kind, op, 0, plant_model=pm_, **gains).stable():
        return 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if build_loop(kind, op, mid, plant_model=pm_, **gains).stable():
            lo = mid
        else:
            hi = mid
    return hi


def flies_unstable(kind, op: OperatingPoint, latency: int, duration: float = 8.0, kick: float = 0.02,
                   **gains) -> bool:
    """Whether the flying code (``autopilot.loop.ControlLoop``: the nonlinear plant ``op.params`` at its
    own step, controller ``kind``'s kernels, ideal sensors with ``latency`` ticks) diverges from the
    hover trim after a kick of ``kick`` rad/s on every body rate: the body rates' RMS over the run's
    last quarter exceeds that over its second quarter (a growing oscillation), or the attitude passes
    0.5 rad. The closed-loop counterpart of :func:`onset_latency`."""
    from autopilot.loop import ControlLoop          # (the loop that flies; imported when needed)
    plant = Plant(op.params, Environment())
    sens = Sensors(plant, SensorConfig(latency=int(latency)))
    ctrl = make_controller(kind, **gains)
    ctrl.set_line_length(op.params.cable_length)
    loop = ControlLoop(plant, ctrl, sens, physics_hz=round(1.0 / plant.dt),
                       control_hz=CONTROL_HZ)
    s0 = State(0.0, op.x0.copy())
    loop.reset(s0.replace(omega=(kick, kick, kick)), volts=op.v0)
    sp = Setpoint(pos=op.home, vel=np.zeros(3), acc=np.zeros(3), yaw=0.0)
    n = int(round(duration * CONTROL_HZ))
    w = np.empty(n)
    for k in range(n):
        loop.tick(sp)
        st = loop.state
        if max(abs(st.euler[0]), abs(st.euler[1])) > 0.5 or not np.all(np.isfinite(st.omega)):
            return True
        w[k] = float(np.dot(st.omega, st.omega))
    q = n // 4
    return bool(np.sqrt(np.mean(w[3 * q:])) > np.sqrt(np.mean(w[q:2 * q])))
