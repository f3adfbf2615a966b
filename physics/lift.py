"""Lift margin: how much water the vehicle can carry at a given battery voltage.

The thrust a rotor can make at voltage V is b Omega_ss(V)^2, with Omega_ss the steady-state rotor
speed of (1.13). The vehicle can lift a load of mass m when 4 b Omega_ss(V)^2 >= (1 + margin) (M + m) g;
``margin`` keeps thrust in reserve for control (0.25: hover at <= 80 % of the available thrust).
"""
from __future__ import annotations

from physics.params import PlantParams


def max_thrust(voltage: float, params: PlantParams | None = None) -> float:
    p = params or PlantParams.from_seed()
    om = p.motor_steady_speed(voltage)
    return 4.0 * p.vehicle_thrust_factor * om * om


def max_load_mass(voltage: float, margin: float = 0.25, params: PlantParams | None = None) -> float:
    """Largest total hanging mass (canister + water), kg, liftable with the thrust margin."""
    p = params or PlantParams.from_seed()
    return max_thrust(voltage, p) / ((1.0 + margin) * p.vehicle_gravity) - p.vehicle_mass


def max_fill_ml(battery_voltage: float, margin: float = 0.25, params: PlantParams | None = None) -> float:
    """Largest sample volume (mL) the vehicle can lift at ``battery_voltage`` (0 .. canister volume)."""
    p = params or PlantParams.from_seed()
    water = (max_load_mass(battery_voltage, margin, p) - p.canister_mass) / p.water_density
    return max(0.0, min(p.canister_volume, water)) * 1e6
