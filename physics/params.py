"""Plant constants: the seed's appendix 5.6 and chapter 4, plus what a physical plant needs beyond
them (battery, canister inlet, ground contact). One frozen parameter set, loadable from YAML.

YAML layout (every section and key optional; unknown keys and out-of-range values are refused with
an error naming the key and the file)::

    vehicle:   {mass: 1.0, arm_length: 0.24, ixx: 8.1e-3, ...}
    motor:     {gear_ratio: 5.6, km: 6.3e-3, ...}
    ...
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from physics import layout as Lx
from physics.schema import ConfigError, Field, read_yaml_file




# one Field per constant, named "section.key" (the YAML layout above)
_ROWS: list[tuple[str, str, float, float, float, str, str]] = [
    ("vehicle", "mass", 1.0, 0.05, 50.0, "kg", "quadrotor mass M_q (App. 5.6)"),
    ("vehicle", "gravity", 9.8, 9.0, 10.5, "m/s^2", "gravitational acceleration g (App. 5.6)"),
    ("vehicle", "arm_length", 0.24, 0.02, 2.0, "m", "arm length l, motor to CM (App. 5.6)"),
    ("vehicle", "ixx", 8.1e-3, 1e-5, 10.0, "kg m^2", "I_XX (App. 5.6)"),
    ("vehicle", "iyy", 8.101e-3, 1e-5, 10.0, "kg m^2", "I_YY (App. 5.6)"),
    ("vehicle", "izz", 14.2e-3, 1e-5, 10.0, "kg m^2", "I_ZZ (App. 5.6)"),
    ("vehicle", "thrust_factor", 54.2e-6, 1e-8, 1e-2, "N s^2", "thrust factor b (App. 5.6)"),
    ("vehicle", "drag_factor", 1.1e-6, 1e-10, 1e-3, "N m s^2", "rotor drag (yaw) factor d (App. 5.6)"),
    ("vehicle", "leg_height", 0.15, 0.01, 1.0, "m", "height of the CM above the ground when landed"),
    ("motor", "gear_ratio", 5.6, 0.1, 100.0, "", "gearbox reduction N (App. 5.6)"),
    ("motor", "km", 6.3e-3, 1e-5, 1.0, "N m/A", "mechanical motor constant K_M (App. 5.6)"),
    ("motor", "ke", 6.3e-3, 1e-5, 1.0, "V s/rad", "electrical motor constant K_E (App. 5.6)"),
    ("motor", "jp", 72.8e-6, 1e-9, 1e-2, "kg m^2", "propeller inertia J_P (App. 5.6)"),
    ("motor", "jm", 1.1e-6, 1e-10, 1e-2, "kg m^2", "motor inertia J_M (App. 5.6)"),
    ("motor", "efficiency", 0.9, 0.1, 1.0, "", "gearbox efficiency eta (App. 5.6)"),
    ("motor", "resistance", 0.6, 0.01, 10.0, "ohm", "motor resistance R (App. 5.6)"),
    ("air", "quad_drag", 0.01, 0.0, 1.0, "kg/m", "quad aerodynamic drag K of (4.2)"),
    ("air", "density", 1.2, 0.5, 1.5, "kg/m^3", "air density (load air drag)"),
    ("air", "load_cd", 0.47, 0.0, 2.0, "", "drag coefficient of the canister in air"),
    ("cable", "length", 0.25, 0.05, 20.0, "m", "cable length L (App. 5.6)"),
    ("cable", "r_pen", 0.05, 0.0, 1.0, "m", "attachment point below the CM r_pen (App. 5.6, ERRATA 5)"),
    ("canister", "mass", 0.1, 0.005, 10.0, "kg", "empty canister mass m_pen (App. 5.6)"),
    ("canister", "radius", 0.05, 0.005, 1.0, "m", "canister sphere radius (ch. 4)"),
    ("canister", "water_cd", 0.4, 0.0, 2.0, "", "drag coefficient C_d in water (4.1)"),
    ("canister", "inlet_diameter", 0.006, 0.0005, 0.1, "m", "bottom inlet diameter (orifice law)"),
    ("canister", "inlet_cd", 0.61, 0.1, 1.0, "", "inlet discharge coefficient (sharp orifice)"),
    ("canister", "added_mass", 1.0, 0.0, 1.0, "", "added-mass factor (1 = 1/2 rho V_submerged)"),
    ("water", "density", 987.0, 900.0, 1100.0, "kg/m^3", "water density rho (ch. 4)"),
    ("battery", "cells", 3, 1, 14, "", "LiPo cells in series"),
    ("battery", "capacity_mah", 2200.0, 100.0, 100000.0, "mAh", "battery capacity"),
    ("battery", "internal_resistance", 0.05, 0.0, 2.0, "ohm", "pack internal resistance"),
    ("battery", "initial_soc", 1.0, 0.05, 1.0, "", "state of charge at start (1 = full)"),
    ("contact", "load_stiffness", 2.0e4, 1e2, 1e6, "N/m", "ground stiffness under the canister"),
    ("contact", "friction", 0.6, 0.0, 2.0, "", "Coulomb friction coefficient on the ground"),
    ("contact", "ground_z", 0.0, -1e4, 1e4, "m", "ground height (local ENU) outside water bodies"),
    ("integration", "dt", 0.001, 1e-5, 0.01, "s", "fixed RK4 step"),
]
_INT_KEYS = {("battery", "cells")}
SPEC: list[Field] = [Field(f"{s}.{k}", "int" if (s, k) in _INT_KEYS else "float", d, lo, hi, u, doc)
                     for s, k, d, lo, hi, u, doc in _ROWS]
_SPEC_BY_NAME = {f.name: f for f in SPEC}
SECTIONS = tuple(dict.fromkeys(f.name.split(".")[0] for f in SPEC))


def _attr(field: Field) -> str:
    """The PlantParams attribute of a SPEC field ("cable.length" -> "cable_length")."""
    return field.name.replace(".", "_")


@dataclass(frozen=True)
class PlantParams:
    """All plant constants, SI. Build with :meth:`from_seed`, :meth:`from_yaml` or :meth:`from_dict`."""

    vehicle_mass: float
    vehicle_gravity: float
    vehicle_arm_length: float
    vehicle_ixx: float
    vehicle_iyy: float
    vehicle_izz: float
    vehicle_thrust_factor: float
    vehicle_drag_factor: float
    vehicle_leg_height: float
    motor_gear_ratio: float
    motor_km: float
    motor_ke: float
    motor_jp: float
    motor_jm: float
    motor_efficiency: float
    motor_resistance: float
    air_quad_drag: float
    air_density: float
    air_load_cd: float
    cable_length: float
    cable_r_pen: float
    canister_mass: float
    canister_radius: float
    canister_water_cd: float
    canister_inlet_diameter: float
    canister_inlet_cd: float
    canister_added_mass: float
    water_density: float
    battery_cells: int
    battery_capacity_mah: float
    battery_internal_resistance: float
    battery_initial_soc: float
    contact_load_stiffness: float
    contact_friction: float
    contact_ground_z: float
    integration_dt: float

    # ---- construction -------------------------------------------------------------------------
    @classmethod
    def from_seed(cls) -> "PlantParams":
        """The seed's constants (App. 5.6, ch. 4) and this project's documented extras."""
        return cls(**{_attr(f): f.check(f.default) for f in SPEC})

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, source: str = "<dict>",
                  base: "PlantParams | None" = None) -> "PlantParams":
        base = base or cls.from_seed()
        if data is None:
            return base
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: plant configuration must be a mapping of sections")
        changes: dict[str, Any] = {}
        for section, body in data.items():
            if not isinstance(body, dict):
                raise ConfigError(f"{source}: '{section}' must be a mapping of keys to numbers")
            for key, value in body.items():
                f = _SPEC_BY_NAME.get(f"{section}.{key}")
                if f is None:
                    if section not in SECTIONS:
                        raise ConfigError(f"{source}: unknown section '{section}' (known: {', '.join(sorted(SECTIONS))})")
                    keys = sorted(g.name.split(".")[1] for g in SPEC if g.name.startswith(section + "."))
                    raise ConfigError(f"{source}: unknown key '{section}.{key}' (known: {', '.join(keys)})")
                changes[_attr(f)] = f.check(value, f"{source}: '{f.name}'")
        return replace(base, **changes)

    @classmethod
    def from_yaml(cls, path: str | Path) -> "PlantParams":
        """Load a YAML file whose top level has the plant sections (or a ``plant:`` section)."""
        data = read_yaml_file(path)
        if isinstance(data, dict) and "plant" in data:
            data = data["plant"]
        return cls.from_dict(data, source=str(path))

    def to_dict(self) -> dict[str, dict[str, float]]:
        out: dict[str, dict[str, float]] = {}
        for f in SPEC:
            s, k = f.name.split(".")
            out.setdefault(s, {})[k] = getattr(self, _attr(f))
        return out

    # ---- derived quantities -------------------------------------------------------------------
    @property
    def j_tp(self) -> float:
        """Total rotor inertia J_TP = J_P + eta N^2 J_M (1.13) = 1.04e-4 kg m^2 for the seed."""
        return self.motor_jp + self.motor_efficiency * self.motor_gear_ratio ** 2 * self.motor_jm

    @property
    def canister_volume(self) -> float:
        """Inner volume of the canister sphere, m^3 (thin shell: equal to its displacement)."""
        return 4.0 / 3.0 * math.pi * self.canister_radius ** 3

    @property
    def total_mass_empty(self) -> float:
        return self.vehicle_mass + self.canister_mass

    def motor_steady_voltage(self, omega: float) -> float:
        """Steady-state inverse of (1.13): V = K_E N Omega + R d Omega^2 / (K_M eta N) (ERRATA §2)."""
        n, eta = self.motor_gear_ratio, self.motor_efficiency
        return (self.motor_ke * n * omega
                + self.motor_resistance * self.vehicle_drag_factor * omega ** 2 / (self.motor_km * eta * n))

    def motor_steady_speed(self, voltage: float) -> float:
        """Steady rotor speed for a constant voltage (positive root of the steady-state (1.13))."""
        n, eta = self.motor_gear_ratio, self.motor_efficiency
        a = self.motor_resistance * self.vehicle_drag_factor / (self.motor_km * eta * n)
        b = self.motor_ke * n
        return (-b + math.sqrt(b * b + 4 * a * max(voltage, 0.0))) / (2 * a)

    def vector(self) -> np.ndarray:
        """The flat parameter vector of the numerical kernel (internal)."""
        p = np.zeros(Lx.P.SIZE)
        p[Lx.P.M] = self.vehicle_mass
        p[Lx.P.G] = self.vehicle_gravity
        p[Lx.P.L_ARM] = self.vehicle_arm_length
        p[Lx.P.IXX] = self.vehicle_ixx
        p[Lx.P.IYY] = self.vehicle_iyy
        p[Lx.P.IZZ] = self.vehicle_izz
        p[Lx.P.B] = self.vehicle_thrust_factor
        p[Lx.P.D] = self.vehicle_drag_factor
        p[Lx.P.KE] = self.motor_ke
        p[Lx.P.KM] = self.motor_km
        p[Lx.P.ETA] = self.motor_efficiency
        p[Lx.P.NG] = self.motor_gear_ratio
        p[Lx.P.RM] = self.motor_resistance
        p[Lx.P.JTP] = self.j_tp
        p[Lx.P.K_AIR] = self.air_quad_drag
        p[Lx.P.RHO_AIR] = self.air_density
        p[Lx.P.CD_LOAD_AIR] = self.air_load_cd
        p[Lx.P.L_CABLE] = self.cable_length
        p[Lx.P.R_PEN] = self.cable_r_pen
        p[Lx.P.M_SHELL] = self.canister_mass
        p[Lx.P.R_LOAD] = self.canister_radius
        p[Lx.P.CD_LOAD] = self.canister_water_cd
        p[Lx.P.A_INLET] = math.pi * self.canister_inlet_diameter ** 2 / 4
        p[Lx.P.CD_INLET] = self.canister_inlet_cd
        p[Lx.P.V_INT] = self.canister_volume
        p[Lx.P.RHO_W] = self.water_density
        p[Lx.P.CELLS] = self.battery_cells
        p[Lx.P.CAP_C] = self.battery_capacity_mah * 3.6
        p[Lx.P.R_INT] = self.battery_internal_resistance
        p[Lx.P.H_LEG] = self.vehicle_leg_height
        p[Lx.P.K_GND] = self.contact_load_stiffness
        p[Lx.P.MU_GND] = self.contact_friction
        p[Lx.P.GROUND_Z] = self.contact_ground_z
        p[Lx.P.ADDED_MASS] = self.canister_added_mass
        p[Lx.P.ROTOR_REACTION] = 1.0
        p[Lx.P.GYRO] = 1.0
        return p


def spec_markdown() -> str:
    lines = ["| key | default | range | units | meaning |", "|---|---|---|---|---|"]
    for f in SPEC:
        lines.append(f"| `{f.name}` | {f.default:g} | [{f.min:g}, {f.max:g}] | {f.units} | {f.description} |")
    return "\n".join(lines)
