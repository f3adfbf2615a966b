"""The one controller interface: (estimate, setpoint, dt) -> four motor voltages.

Frames and units as everywhere inside: ENU world, FLU body, ZYX Euler angles (phi, theta, psi) in
rad, SI. ``None`` in a setpoint field means "not controlled".
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Estimate:
    """What the controller knows (the sensors step's output, not the plant truth)."""

    t: float
    pos: np.ndarray            # m, ENU
    vel: np.ndarray            # m/s, ENU
    euler: np.ndarray          # rad (phi, theta, psi)
    omega: np.ndarray          # rad/s body (p, q, r)
    battery_voltage: float     # V available to the motors
    payload_mass: float | None = None  # kg hanging on the cable if known (None: use parameters)
    rotor_speeds: np.ndarray | None = None  # rad/s, motors 1..4 (ESC telemetry) if known


@dataclass(frozen=True)
class Setpoint:
    """Position mode (default): ``pos`` (+ optional ``vel`` feed-forward); velocity mode: ``pos`` None
    and ``vel`` given; attitude mode (thesis 4.1, X/Y loops off): ``attitude`` = (phi_d, theta_d) with
    ``pos[2]`` (or ``vel[2]``) for Z. ``yaw`` is psi_d (None: hold). ``vel[2]`` alone with ``pos`` None
    in Z means climb-rate control."""

    pos: np.ndarray | None = None
    vel: np.ndarray | None = None
    acc: np.ndarray | None = None
    yaw: float | None = None
    yaw_rate: float | None = None
    attitude: tuple[float, float] | None = None
    max_tilt: float | None = None   # rad, overrides the parameter (e.g. gentle landing)


@dataclass
class ControlOutput:
    voltages: np.ndarray                      # V, motors 1..4 (1 front, 2 right, 3 rear, 4 left)
    U: np.ndarray = field(default_factory=lambda: np.zeros(4))  # U1 (N), U2..U4 (N m) commanded
    attitude_d: np.ndarray = field(default_factory=lambda: np.zeros(3))  # desired phi, theta, psi


class Controller(Protocol):
    name: str

    def reset(self, est: Estimate) -> None:
        """Initialise integrators/observers for a bumpless start from ``est``."""
        ...

    def update(self, est: Estimate, sp: Setpoint, dt: float) -> ControlOutput: ...
