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
from physics.rotor import ground_effect, inflow_ct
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
    # ---- beyond the seed (docs/physics.md, "Realistic terms"): every switch defaults to the seed's model
    ("motor", "gyro_inertia", 0, 0, 1, "",
     "gyroscopic and rotor-reaction inertia: 0 = J_TP (seed), 1 = J_P + gear_sign N J_M (physical)"),
    ("motor", "gear_sign", -1, -1, 1, "", "+1: the motor turns with the propeller, -1: against it (spur gear)"),
    ("rotor", "radius", 0.15, 0.01, 2.0, "m", "propeller radius R (OS4's 0.3 m propellers; assumed)"),
    ("rotor", "ground_effect", 0, 0, 1, "", "1: ground and water-surface effect on each rotor"),
    ("rotor", "ground_model", 1, 0, 1, "",
     "ground effect: 1 = the quadrotor's (Sanchez-Cuevas et al. 2017), 0 = each rotor alone (Cheeseman-Bennett)"),
    ("rotor", "ground_kb", 2.0, 0.0, 10.0, "",
     "body-lift coefficient K_b of the quadrotor ground effect (2: measured on a quadrotor, Sanchez-Cuevas 2017)"),
    ("rotor", "inflow", 0, 0, 1, "", "1: thrust against axial inflow (blade-element momentum theory)"),
    ("rotor", "solidity", 0.1, 0.01, 0.5, "", "blade solidity sigma of the inflow model (lift slope 5.73 /rad)"),
    ("rotor", "drag", 0.0, 0.0, 0.01, "N s/(m rad)",
     "rotor drag / blade flapping k_rd: F = -k_rd sum(Omega) v_air in the rotor plane (0 = off)"),
    ("rotor", "water_drag", 0.005, 0.0, 1.0, "N m s", "viscous torque on a submerged propeller (ditching)"),
    ("cable", "elastic", 0, 0, 1, "", "1: axial stiffness EA/L and damping (tension-only); 0: rigid rod, jerks (seed)"),
    ("cable", "ea", 2000.0, 10.0, 1e7, "N",
     "axial rigidity E A (1 mm nylon: 2 kN): the elastic cable, and the rigid one's equivalent snatch peak"),
    ("cable", "damping", 2.5, 0.0, 1000.0, "N s/m", "axial damping of the elastic cable"),
    ("contact", "legs", 0, 0, 1, "", "1: compliant legs with friction (bounce, tip-over); 0: touchdown snaps level (seed)"),
    ("contact", "water_is_ground", 1, 0, 1, "", "1: a water surface holds the quad like ground (seed); 0: it ditches"),
    ("contact", "leg_stiffness", 2000.0, 10.0, 1e6, "N/m", "stiffness of each foot (and of the arm and top points)"),
    ("contact", "leg_damping", 13.0, 0.0, 1e4, "N s/m", "damping of each foot (0.3 of critical for 1 kg on four)"),
    ("contact", "leg_spread", 0.2, 0.01, 2.0, "m", "distance of the feet (one under each arm) from the body's z axis"),
    ("contact", "top_height", 0.05, 0.0, 1.0, "m", "height of the top contact point above the CM"),
    ("contact", "hard_landing_speed", 1.5, 0.05, 20.0, "m/s", "touchdown speed above which a landing is hard"),
    ("contact", "hard_landing_load", 150.0, 1.0, 1e5, "N", "peak leg load above which a landing is hard"),
    ("frame", "volume", 4e-4, 0.0, 0.1, "m^3", "closed volume of frame, battery and motors (buoyancy when ditched)"),
    ("frame", "height", 0.06, 0.005, 1.0, "m", "vertical extent of that volume, about the CM and the motor pods"),
    ("frame", "water_cda", 0.04, 0.0, 1.0, "m^2", "drag area C_d A of the frame in water"),
]
_INT_KEYS = {("battery", "cells"), ("motor", "gyro_inertia"), ("motor", "gear_sign"), ("rotor", "ground_effect"),
             ("rotor", "ground_model"), ("rotor", "inflow"), ("cable", "elastic"), ("contact", "legs"), ("contact", "water_is_ground")}
# lift-curve slope of the blade sections (thin aerofoil 2 pi, less 9 % for real sections; Leishman 2006)
LIFT_SLOPE = 5.73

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
    motor_gyro_inertia: int
    motor_gear_sign: int
    rotor_radius: float
    rotor_ground_effect: int
    rotor_ground_model: int
    rotor_ground_kb: float
    rotor_inflow: int
    rotor_solidity: float
    rotor_drag: float
    rotor_water_drag: float
    cable_elastic: int
    cable_ea: float
    cable_damping: float
    contact_legs: int
    contact_water_is_ground: int
    contact_leg_stiffness: float
    contact_leg_damping: float
    contact_leg_spread: float
    contact_top_height: float
    contact_hard_landing_speed: float
    contact_hard_landing_load: float
    frame_volume: float
    frame_height: float
    frame_water_cda: float

    def __post_init__(self) -> None:
        """Cross-checks of values that are each in range but do not fit together."""
        if self.motor_gear_sign not in (-1, 1):
            raise ConfigError(f"'motor.gear_sign' = {self.motor_gear_sign!r} must be +1 or -1")
        dt = self.integration_dt
        if self.cable_elastic:
            w = math.sqrt(self.cable_stiffness * (1.0 / self.canister_mass + 1.0 / self.vehicle_mass))
            if w * dt > 0.6:
                raise ConfigError(
                    f"'cable.ea' = {self.cable_ea:g} N on 'cable.length' {self.cable_length:g} m with "
                    f"'canister.mass' {self.canister_mass:g} kg: axial frequency {w:.0f} rad/s needs "
                    f"'integration.dt' <= {0.6 / w:.2e} s (is {dt:g} s) or a softer elastic cable")
        if self.contact_legs:
            w = math.sqrt(self.contact_leg_stiffness * self._contact_mobility())
            if w * dt > 0.6:
                raise ConfigError(
                    f"'contact.leg_stiffness' = {self.contact_leg_stiffness:g} N/m: leg frequency "
                    f"{w:.0f} rad/s needs 'integration.dt' <= {0.6 / w:.2e} s (is {dt:g} s)")
        if self.rotor_ground_effect and self.rotor_ground_model:
            g = self.ground_effect_factor(0.5 * self.rotor_radius)       # the largest factor (held below R/2)
            if not (0.0 < g <= 4.0):
                raise ConfigError(
                    f"'rotor.radius' {self.rotor_radius:g} m, 'vehicle.arm_length' {self.vehicle_arm_length:g} m "
                    f"and 'rotor.ground_kb' {self.rotor_ground_kb:g}: the quadrotor ground effect at R/2 "
                    f"would multiply the thrust by {'more than 4' if g > 4.0 or g <= 0.0 else g} (rotors too "
                    f"large for their spacing, or K_b too large): use 'rotor.ground_model' 0 or fit K_b")

    def _contact_mobility(self) -> float:
        """Largest 1/mass (1/kg) a contact point of the quad sees, four points acting together:
        translation 4/M and rotation 4 r^2/I with r the largest point radius."""
        r2 = max(self.contact_leg_spread ** 2 + self.vehicle_leg_height ** 2, self.vehicle_arm_length ** 2,
                 self.contact_top_height ** 2)
        return max(4.0 / self.vehicle_mass, 4.0 * r2 / min(self.vehicle_ixx, self.vehicle_iyy, self.vehicle_izz))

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
        try:
            return replace(base, **changes)
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None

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

    @property
    def j_gyro(self) -> float:
        """Inertia of the rotors' gyroscopic and reaction torques, kg m^2. Seed (``motor.gyro_inertia``
        0): J_TP, the inertia reflected into the motor equation. Physical (1): the spinning parts'
        angular momentum per rad/s of propeller speed, J_P + s N J_M (motor at N Omega, s = gear_sign):
        6.66e-5 for the seed's spur gear (s = -1), J_TP is 56 % larger."""
        if self.motor_gyro_inertia:
            return self.motor_jp + self.motor_gear_sign * self.motor_gear_ratio * self.motor_jm
        return self.j_tp

    @property
    def cable_stiffness(self) -> float:
        """Axial stiffness of the cable, EA / L (N/m): 8000 N/m for the defaults."""
        return self.cable_ea / self.cable_length

    @property
    def rotor_area(self) -> float:
        return math.pi * self.rotor_radius ** 2

    @property
    def rotor_hover_ct(self) -> float:
        """Static thrust coefficient C_T0 = b / (rho A R^2) (T = C_T rho A (Omega R)^2): 0.0284 for the seed."""
        return self.vehicle_thrust_factor / (self.air_density * self.rotor_area * self.rotor_radius ** 2)

    @property
    def rotor_inflow_constants(self) -> tuple[float, float]:
        """(k, th) of the blade-element thrust C_T = k (th - lambda): k = sigma a / 4 and th = 2 theta_0 / 3
        chosen so that the static C_T0 (hover inflow lambda_h = sqrt(C_T0 / 2)) is the seed's b."""
        k = self.rotor_solidity * LIFT_SLOPE / 4.0
        ct0 = self.rotor_hover_ct
        return k, ct0 / k + math.sqrt(ct0 / 2.0)

    @property
    def rotor_spacing(self) -> float:
        """Distance between adjacent rotor axes, m (plus layout: sqrt(2) l = 0.339 m for the seed)."""
        return math.sqrt(2.0) * self.vehicle_arm_length

    def ground_effect_factor(self, z: float) -> float:
        """T / T_free of a rotor ``z`` (m) above the surface below it, by ``rotor.ground_model`` (1 with
        ``rotor.ground_effect`` off): ``physics.rotor.ground_effect``."""
        if not self.rotor_ground_effect:
            return 1.0
        return float(ground_effect(float(z), self.rotor_radius,
                                   self.rotor_spacing if self.rotor_ground_model else 0.0, self.rotor_ground_kb))

    @property
    def leg_rest_sag(self) -> float:
        """Static compression of the four feet under the quad's weight, m (compliant legs)."""
        return self.vehicle_mass * self.vehicle_gravity / (4.0 * self.contact_leg_stiffness)

    @property
    def tip_angle(self) -> float:
        """Tilt (rad) beyond which the quad standing on its feet falls over: the CM passes over the
        edge between two neighbouring feet (plus layout: r/sqrt(2) from the centre): 43 deg."""
        return math.atan2(self.contact_leg_spread / math.sqrt(2.0), self.vehicle_leg_height)

    @property
    def contact_slip_damping(self) -> float:
        """Viscous regularisation of the feet's Coulomb friction, N s/m per point: the largest that
        the fixed RK4 step integrates stably (rate <= 1/dt with four points acting): 32.4 for the seed."""
        return 1.0 / (self.integration_dt * self._contact_mobility())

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
        p[Lx.P.JGYRO] = self.j_gyro
        p[Lx.P.ROTOR_R] = self.rotor_radius
        p[Lx.P.GROUND_EFFECT] = float(self.rotor_ground_effect)
        p[Lx.P.GE_SPACING] = self.rotor_spacing if self.rotor_ground_model else 0.0
        p[Lx.P.GE_KB] = self.rotor_ground_kb
        p[Lx.P.INFLOW] = float(self.rotor_inflow)
        k, th = self.rotor_inflow_constants
        p[Lx.P.INFLOW_K] = k
        p[Lx.P.INFLOW_TH] = th
        p[Lx.P.INFLOW_CT0] = inflow_ct(0.0, k, th)   # the kernel's own C_T(0): the factor is exactly 1 at hover
        p[Lx.P.ROTOR_DRAG] = self.rotor_drag
        p[Lx.P.WATER_GROUND] = float(self.contact_water_is_ground)
        p[Lx.P.FRAME_V] = self.frame_volume
        p[Lx.P.FRAME_H] = self.frame_height
        p[Lx.P.FRAME_CDA] = self.frame_water_cda
        p[Lx.P.ROTOR_WATER] = self.rotor_water_drag
        p[Lx.P.LEGS] = float(self.contact_legs)
        p[Lx.P.K_LEG] = self.contact_leg_stiffness
        p[Lx.P.C_LEG] = self.contact_leg_damping
        p[Lx.P.R_FOOT] = self.contact_leg_spread
        p[Lx.P.H_TOP] = self.contact_top_height
        p[Lx.P.C_SLIP] = self.contact_slip_damping
        p[Lx.P.HARD_V] = self.contact_hard_landing_speed
        p[Lx.P.HARD_F] = self.contact_hard_landing_load
        p[Lx.P.CABLE_ELASTIC] = float(self.cable_elastic)
        p[Lx.P.K_CABLE] = self.cable_stiffness
        p[Lx.P.C_CABLE] = self.cable_damping
        p[Lx.P.DT] = self.integration_dt
        return p


def spec_markdown() -> str:
    lines = ["| key | default | range | units | meaning |", "|---|---|---|---|---|"]
    for f in SPEC:
        lines.append(f"| `{f.name}` | {f.default:g} | [{f.min:g}, {f.max:g}] | {f.units} | {f.description} |")
    return "\n".join(lines)
