"""The sensors step: plant truth (``physics.State``) -> the controller's :class:`Estimate`.

Stands for IMU + EKF + battery monitor as a whole: white noise on position, velocity, attitude and
body rates, a constant gyro bias drawn once, battery-voltage noise, and a latency of a whole number
of control ticks. Every random number comes from the injected ``numpy.random.Generator``.
``SensorConfig.ideal()`` (all zero) is what the thesis experiments use; ``SensorConfig.from_params``
reads the ``SENS_*`` parameters (realistic defaults for the emulator).

The battery voltage comes from ``plant.outputs`` (the terminal voltage under load), which costs
~40 us, so it is refreshed every ``battery_every`` ticks (a real monitor samples at 10-50 Hz).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot.control import fast as F
from autopilot.control.base import Estimate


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

    @classmethod
    def ideal(cls) -> "SensorConfig":
        return cls()

    @classmethod
    def from_params(cls, params=None) -> "SensorConfig":
        from autopilot.control.params import gains

        g = gains(params)
        return cls(g["SENS_GYRO_NOISE"], g["SENS_GYRO_BIAS"], g["SENS_ATT_NOISE"], g["SENS_POS_NOISE"],
                   g["SENS_VEL_NOISE"], g["SENS_BATT_NOISE"], int(g["SENS_LATENCY"]))

    @property
    def noisy(self) -> bool:
        return any(v > 0.0 for v in (self.gyro_noise, self.gyro_bias, self.att_noise, self.pos_noise,
                                     self.vel_noise, self.batt_noise))


class Sensors:
    """``measure(state, volts) -> Estimate`` once per control tick (``plant`` gives the battery
    voltage and the canister's mass)."""

    def __init__(self, plant, config: SensorConfig | None = None, rng: np.random.Generator | None = None):
        self.plant = plant
        self.cfg = config or SensorConfig.ideal()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        c = self.cfg
        self.bias = self.rng.normal(0.0, c.gyro_bias, 3) if c.gyro_bias > 0 else np.zeros(3)
        self._queue: deque = deque(maxlen=c.latency + 1)
        self._vbat = None
        self._k = 0
        p = plant.params
        self._m_shell, self._rho = p.canister_mass, p.water_density
        self._cfg_seen = None
        self._kin = getattr(plant, "kinematics", None)
        self._batt = getattr(plant, "battery_voltage", None)

    def reset(self) -> None:
        self._queue.clear()
        self._vbat = None
        self._k = 0

    def _config_changed(self) -> None:
        c = self._cfg_seen = self.cfg
        self._noisy = c.noisy
        self._scale = np.repeat([c.pos_noise, c.vel_noise, c.att_noise, c.gyro_noise], 3)

    def measure(self, state, volts=None) -> Estimate:
        c = self.cfg
        if c is not self._cfg_seen:
            self._config_changed()
        if self._vbat is None or self._k % c.battery_every == 0:
            self._vbat = (self._batt(state, volts) if self._batt is not None
                          else self.plant.outputs(state, volts).battery_voltage)
        self._k += 1
        # one flat vector E (autopilot.control.fast.E_*) whose slices are the estimate's arrays: the
        # controller reads it without repacking
        E = np.empty(_NE)
        if self._kin is not None:
            kin = self._kin(state)
        else:
            kin = np.concatenate([state.pos, state.vel, state.euler, state.omega, state.rotor_speeds])
        vb = self._vbat
        if self._noisy:
            n = self.rng.normal(0.0, 1.0, 13)
            _sense_noisy(kin, self.bias, self._scale, n, E)   # pos + pos_noise n ... (omega + bias) + ..
            vb = vb + c.batt_noise * n[12]
        else:
            E[1:13] = kin[0:12]
        m = (self._m_shell + self._rho * state.fill_volume) if c.report_payload else None
        t = state.t
        E[0] = t
        E[13] = vb
        E[14] = 0.0 if m is None else m
        E[15] = 0.0 if m is None else 1.0
        est = object.__new__(Estimate)             # (frozen dataclass: fill its fields directly)
        est.__dict__.update(t=t, pos=E[1:4], vel=E[4:7], euler=E[7:10], omega=E[10:13],
                            battery_voltage=vb, payload_mass=m,
                            rotor_speeds=kin[12:16] if c.report_rotors else None, _flat=E)
        if c.latency == 0:
            return est
        self._queue.append(est)
        return self._queue[0]


_NE = F.NE
_sense_noisy = F.sense_noisy
