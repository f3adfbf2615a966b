"""Lift margin: how much water the vehicle can carry at a given battery voltage.

The thrust a rotor can make at voltage V is b Omega_ss(V)^2, with Omega_ss the steady-state rotor
speed of (1.13). The vehicle can lift a load of mass m when 4 b Omega_ss(V)^2 >= (1 + margin) (M + m) g;
``margin`` keeps thrust in reserve for control (0.25: hover at <= 80 % of the available thrust).
"""
from __future__ import annotations

import math

from physics.params import PlantParams


def max_fill_ml(battery_voltage: float, margin: float = 0.25, params: PlantParams | None = None) -> float:
    """Largest sample volume (mL) the vehicle can lift at ``battery_voltage`` (0 .. canister volume)."""
    return max_fill_function(params, margin)(battery_voltage)


def max_fill_function(params: PlantParams | None = None, margin: float = 0.25):
    """:func:`max_fill_ml` of ``params`` and ``margin`` as a function of the voltage alone, with the
    parameters' arithmetic done once (the vehicle asks at every navigation tick in AUTO)."""
    p = params or PlantParams.from_seed()
    steady_speed = p.motor_steady_speed                                         # Omega_ss(V), (1.13)
    k = 4.0 * p.vehicle_thrust_factor                                          # 4 b: the rotors' thrust
    weight = (1.0 + margin) * p.vehicle_gravity                                # (1 + margin) g
    m, m_can, rho, vol = p.vehicle_mass, p.canister_mass, p.water_density, p.canister_volume

    def fill_ml(battery_voltage: float) -> float:
        om = steady_speed(battery_voltage)
        water = ((k * om * om) / weight - m - m_can) / rho
        return max(0.0, min(vol, water)) * 1e6
    return fill_ml


class LiftLimit:
    """:func:`max_fill_ml` of ``params`` as a callable of the voltage that recomputes only when the
    voltage changes by 10 mV or more (the vehicle asks at every navigation tick in AUTO; the value
    at the voltage that changed it is kept)."""

    def __init__(self, params: PlantParams | None = None, margin: float = 0.25):
        self._fn = max_fill_function(params, margin)
        self._key: float | None = None
        self._value = math.inf

    def __call__(self, battery_voltage: float) -> float:
        key = round(battery_voltage, 2)
        if key != self._key:
            self._key, self._value = key, self._fn(battery_voltage)
        return self._value
