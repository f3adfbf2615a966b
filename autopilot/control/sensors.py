"""The sensors step: plant truth -> the controller's estimate (layout ``E``).

Stands for IMU + EKF + battery monitor as a whole: white noise on position, velocity, attitude and
body rates, a constant gyro bias drawn once, battery-voltage noise, and a latency of a whole number
of control ticks. Every random number comes from the injected ``numpy.random.Generator``.
``SensorConfig.ideal()`` (all zero) is what the thesis experiments use; ``SensorConfig.from_params``
reads the ``SENS_*`` parameters (realistic defaults for the emulator).

The battery voltage is the plant's terminal voltage under load (one evaluation of the plant's
derivatives), refreshed every ``battery_every`` ticks (a real monitor samples at 10-50 Hz). The same
evaluation gives the canister's buoyancy, which its depth (pressure) sensor and its known shape imply:
the estimate's ``LOAD_W`` is the load's apparent weight (canister + water) g - buoyancy, in N, what
the controllers' weight feed-forward uses (submerged, the full canister weighs ~1 N, not 6 N).

:func:`sense` (numba) is the step; the control loop's kernel calls it every tick, and
:meth:`Sensors.measure` calls it for one measurement from Python.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.control.base import Estimate
from autopilot.control.params import gains
from autopilot.layout import E, SN
from physics.dynamics import derivatives
from physics.geometry import rotation_entries, wrap_pi
from physics import layout as Lx
from physics.jit import kernel


@dataclass(frozen=True)
class SensorConfig:
    gyro_noise: float = 0.0      # rad/s, sd per tick
    gyro_bias: float = 0.0       # rad/s, sd of the constant bias per axis
    att_noise: float = 0.0       # rad
    pos_noise: float = 0.0       # m
    vel_noise: float = 0.0       # m/s
    batt_noise: float = 0.0      # V
    latency: int = 0             # control ticks
    battery_every: int = 10      # ticks between battery-voltage refreshes
    report_payload: bool = True  # estimate carries the hanging mass (canister + water)
    report_rotors: bool = True   # estimate carries rotor speeds (ESC telemetry)

    def __post_init__(self):
        for name in ("gyro_noise", "gyro_bias", "att_noise", "pos_noise", "vel_noise", "batt_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"SensorConfig.{name} = {v!r}: a standard deviation must be finite and >= 0")
        if int(self.latency) != self.latency or self.latency < 0:
            raise ValueError(f"SensorConfig.latency = {self.latency!r}: a whole number of ticks >= 0")
        if int(self.battery_every) != self.battery_every or self.battery_every < 1:
            raise ValueError(f"SensorConfig.battery_every = {self.battery_every!r}: a whole number of ticks >= 1")

    @classmethod
    def ideal(cls) -> "SensorConfig":
        return cls()

    @classmethod
    def from_params(cls, params=None) -> "SensorConfig":
        g = gains(params)
        return cls(g["SENS_GYRO_NOISE"], g["SENS_GYRO_BIAS"], g["SENS_ATT_NOISE"], g["SENS_POS_NOISE"],
                   g["SENS_VEL_NOISE"], g["SENS_BATT_NOISE"], int(g["SENS_LATENCY"]))

    @property
    def noisy(self) -> bool:
        return any(v > 0.0 for v in (self.gyro_noise, self.gyro_bias, self.att_noise, self.pos_noise,
                                     self.vel_noise, self.batt_noise))


@kernel
def sense_noisy(x, bias, scale, n, est):
    """``est[E.POS:E.OMG + 3]`` = (pos, vel, euler, omega + bias) of the plant state ``x`` + scale n,
    the yaw wrapped to [-pi, pi)."""
    for i in range(12):
        v = x[i]
        if i >= 9:
            v = v + bias[i - 9]
        est[E.POS + i] = v + scale[i] * n[i]
    est[E.EUL + 2] = wrap_pi(est[E.EUL + 2])


@kernel
def nav_errors(sn, row):
    """The navigation filter's errors (autopilot.ekf) added to one measurement ``row`` (layout E), after
    growing them over one control period: the height source's drift and the yaw error's rate always,
    the velocity error by the uncorrected accelerometer bias and the position error by it while dead
    reckoning; with no aiding at all (EKF3's AID_NONE) the horizontal position is held and the horizontal
    velocity reads 0. docs/control.md, "The navigation filter"."""
    dt = sn[SN.EST_DT]
    dr = sn[SN.EST_DR] != 0.0
    for j in range(3):
        if dr:
            sn[SN.EV + j] += sn[SN.EB + j] * dt
            sn[SN.EP + j] += sn[SN.EV + j] * dt
        sn[SN.EP + j] += sn[SN.EPR + j] * dt
        row[E.POS + j] += sn[SN.EP + j]
        row[E.VEL + j] += sn[SN.EV + j]
    sn[SN.EPSI] += sn[SN.EPSIR] * dt
    row[E.EUL + 2] = wrap_pi(row[E.EUL + 2] + sn[SN.EPSI])
    if sn[SN.EFRZ] != 0.0:
        for j in range(2):
            row[E.POS + j] = sn[SN.EFZ + j]
            row[E.VEL + j] = 0.0


@kernel
def sense(t, x, V, sn, Q, nz, p, env, water, noise, dx, aux, est):
    """One sensors step at time ``t`` (s) of the plant state ``x`` under the held voltages ``V``:
    the battery voltage refreshed when due (the plant's derivatives with its held noise ``noise``;
    ``dx``, ``aux`` scratch), the measurement with the standard-normal draws ``nz`` (13: pos, vel,
    euler, omega, battery) pushed into the latency queue ``Q`` (LATENCY + 1 rows of layout E), and the
    oldest estimate in the queue into ``est``. ``sn``: the sensors' vector (layout SN)."""
    if sn[SN.HAS_VBAT] == 0.0 or int(sn[SN.K]) % int(sn[SN.BATT_EVERY]) == 0:
        derivatives(t, x, V, p, env, water, noise, dx, aux)
        sn[SN.VBAT] = aux[Lx.AUX.VBUS]
        sn[SN.BUOY] = aux[Lx.AUX.BUOY]
        sn[SN.HAS_VBAT] = 1.0
    sn[SN.K] += 1.0
    rows = int(sn[SN.LATENCY]) + 1
    n = int(sn[SN.QN])
    row = Q[n % rows]
    vb = sn[SN.VBAT]
    if sn[SN.NOISY] != 0.0:
        sense_noisy(x, sn[SN.BIAS:SN.BIAS + 3], sn[SN.SCALE:SN.SCALE + 12], nz, row)
        vb = vb + sn[SN.BATT_NOISE] * nz[12]
    else:
        for j in range(12):
            row[E.POS + j] = x[j]
    if sn[SN.EST] != 0.0:
        nav_errors(sn, row)
    row[E.T] = t
    row[E.VBUS] = vb
    if sn[SN.PAYLOAD] != 0.0 and p[Lx.P.LOAD_FREE] != 0.0:
        row[E.MASS] = 0.0          # the load cell: nothing hangs on the cable any more
        row[E.HAS_MASS] = 1.0
        row[E.LOAD_W] = 0.0
        row[E.HAS_LOAD_W] = 1.0
    elif sn[SN.PAYLOAD] != 0.0:
        m = sn[SN.M_SHELL] + sn[SN.RHO] * x[Lx.X.FILL]
        row[E.MASS] = m
        row[E.HAS_MASS] = 1.0
        row[E.LOAD_W] = m * p[Lx.P.G] - sn[SN.BUOY]
        row[E.HAS_LOAD_W] = 1.0
    else:
        row[E.MASS] = 0.0
        row[E.HAS_MASS] = 0.0
        row[E.LOAD_W] = 0.0
        row[E.HAS_LOAD_W] = 0.0
    # the load relative to the attachment point s_B = (0, 0, -r_pen) (body), and its rate
    r = p[Lx.P.R_PEN]
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = rotation_entries(x[Lx.X.EUL], x[Lx.X.EUL + 1], x[Lx.X.EUL + 2])
    r0, r1, r2 = (R00, R10, R20), (R01, R11, R21), (R02, R12, R22)     # R e1, R e2, R e3
    pq, qq = x[Lx.X.OMG], x[Lx.X.OMG + 1]
    for j in range(3):
        row[E.LREL + j] = x[Lx.X.LPOS + j] - x[Lx.X.POS + j] + r * r2[j]
        row[E.LVREL + j] = x[Lx.X.LVEL + j] - x[Lx.X.VEL + j] - r * (-qq * r0[j] + pq * r1[j])
    row[E.HAS_LREL] = 0.0 if p[Lx.P.LOAD_FREE] != 0.0 else 1.0   # (a detached load is not the pendulum's)
    if sn[SN.ROTORS] != 0.0:
        for j in range(4):
            row[E.ROT + j] = x[Lx.X.ROT + j]
        row[E.HAS_ROT] = 1.0
    else:
        for j in range(4):
            row[E.ROT + j] = 0.0
        row[E.HAS_ROT] = 0.0
    n += 1
    sn[SN.QN] = n
    oldest = Q[0] if n <= rows else Q[n % rows]
    for j in range(E.SIZE):
        est[j] = oldest[j]


class Sensors:
    """The sensors of ``plant`` (which gives the battery voltage and the canister's mass): the
    configuration ``cfg`` (assignable; applied at the next measurement), the generator ``rng``, the
    gyro ``bias`` drawn at construction, and the step's vectors: ``vector`` (layout SN) and ``queue``
    (the latency queue). :meth:`measure` is one step from Python; the control loop steps them in its
    kernel."""

    def __init__(self, plant, config: SensorConfig | None = None, rng: np.random.Generator | None = None):
        self.plant = plant
        self.cfg = config or SensorConfig.ideal()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        c = self.cfg
        self.bias = self.rng.normal(0.0, c.gyro_bias, 3) if c.gyro_bias > 0 else np.zeros(3)
        self.vector = np.zeros(SN.SIZE)
        self.queue = np.zeros((1, E.SIZE))
        p = plant.params
        self._m_shell, self._rho = p.canister_mass, p.water_density
        self._cfg_seen = None
        self._ahead, self._ahead_i = _NO_DRAWS, 0      # drawn ahead, not yet used (see draw)
        self.refresh()

    def refresh(self) -> None:
        """Take over a changed :attr:`cfg` (a new latency empties the queue)."""
        c = self.cfg
        if c is self._cfg_seen:
            return
        v = self.vector
        v[SN.NOISY] = 1.0 if c.noisy else 0.0
        v[SN.BATT_NOISE] = c.batt_noise
        v[SN.BATT_EVERY] = int(c.battery_every)
        v[SN.PAYLOAD] = 1.0 if c.report_payload else 0.0
        v[SN.ROTORS] = 1.0 if c.report_rotors else 0.0
        v[SN.M_SHELL], v[SN.RHO] = self._m_shell, self._rho
        v[SN.BIAS:SN.BIAS + 3] = self.bias
        v[SN.SCALE:SN.SCALE + 12] = np.repeat([c.pos_noise, c.vel_noise, c.att_noise, c.gyro_noise], 3)
        if self.queue.shape[0] != int(c.latency) + 1:
            self.queue = np.zeros((int(c.latency) + 1, E.SIZE))
            v[SN.QN] = 0.0
        v[SN.LATENCY] = int(c.latency)
        self._cfg_seen = c

    @property
    def noisy(self) -> bool:
        return float(self.vector[SN.NOISY]) != 0.0

    def reset(self) -> None:
        """Empty the latency queue; the battery voltage is refreshed at the next measurement."""
        v = self.vector
        v[SN.K] = 0.0
        v[SN.HAS_VBAT] = 0.0
        v[SN.QN] = 0.0

    def draw(self, ticks: int) -> np.ndarray:
        """The standard-normal draws of ``ticks`` steps (13 each; none when ideal): the generator's
        next values in order, drawn ahead in blocks (the same stream as drawing them one call at a
        time: a block costs one call where a navigation period's ten ticks cost one each)."""
        if self.vector[SN.NOISY] == 0.0:
            return _NO_DRAWS
        n = 13 * ticks
        buf, i = self._ahead, self._ahead_i
        if i + n > buf.shape[0]:
            buf = self._ahead = np.concatenate((buf[i:], self.rng.standard_normal(max(_AHEAD, n))))
            i = 0
        self._ahead_i = i + n
        return buf[i:i + n]

    def give_back(self, ticks: int) -> None:
        """Return the last ``ticks`` steps' draws of :meth:`draw` unused (a run that stopped early):
        they are the next ones drawn, so the stream is the same as if they had never been taken."""
        if self.noisy and ticks > 0:
            if 13 * ticks > self._ahead_i:
                raise ValueError(f"give_back({ticks}): more draws than were taken")
            self._ahead_i -= 13 * ticks

    def measure(self, state, volts=None) -> Estimate:
        """One sensors step of the plant ``state`` under ``volts`` (the held motor voltages)."""
        self.refresh()
        est = np.empty(E.SIZE)
        V = np.zeros(4) if volts is None else np.asarray(volts, dtype=np.float64)
        t = float(state.t)
        sense(t, state.as_array(), V, self.vector, self.queue, self.draw(1), *self.plant.kernel_vectors,
              self.plant.noise_at(t), np.empty(Lx.X.SIZE), np.empty(Lx.AUX.SIZE), est)
        return Estimate(est)


_NO_DRAWS = np.zeros(0)
_AHEAD = 13 * 500      # draws per block: 500 ticks (1 s at 500 Hz)
