"""What the vehicle knows at one navigation tick, assembled for its two readers: the GCS bridge
(:func:`telemetry`, a :class:`autopilot.interface.Telemetry`) and the mission executor
(:func:`nav_state`, a :class:`mission.executor.NavState`).

Pure functions of the estimate (``est``: what a real autopilot knows), the plant outputs at the tick
(``truth``: the canister's own sensors, the battery, the motors) and the vehicle's status. SI units,
local ENU metres, radians.
"""
from __future__ import annotations

import math


from autopilot.arming import BOOT_READY_S
from autopilot.interface import LandedState, SystemStatus, Telemetry
from mission.nav import NavState

RANGEFINDER_MAX = 20.0    # m, downward rangefinder range
# s of simulation time until the GPS reports healthy: the instant the estimator counts as converged (the
# pre-arm check; the bridge's EKF_STATUS_REPORT reports convergence from the GPS health)
GPS_READY_S = BOOT_READY_S


def range_down(quad_z: float, ground_z: float, phi: float, theta: float) -> float:
    """The downward rangefinder (m): the quad's height ``quad_z`` above the surface below it
    (``ground_z``: ground or water), tilt-corrected; nan out of range."""
    h = (quad_z - ground_z) / max(0.3, math.cos(phi) * math.cos(theta))
    return h if 0.0 <= h <= RANGEFINDER_MAX else math.nan


def landed_state(landed: bool, armed: bool, phase: str) -> LandedState:
    if landed:
        return LandedState.TAKEOFF if (armed and phase == "takeoff") else LandedState.ON_GROUND
    if phase == "takeoff":
        return LandedState.TAKEOFF
    if phase == "land":
        return LandedState.LANDING
    return LandedState.IN_AIR


def system_status(armed: bool, landed: bool, phase: str, failsafes, crashed: bool = False) -> SystemStatus:
    """EMERGENCY once crashed; CRITICAL while a failsafe is active (a lost GCS link only counts in flight)."""
    if crashed:
        return SystemStatus.EMERGENCY
    if set(failsafes) - {"gcs"} or ("gcs" in failsafes and armed and not landed):
        return SystemStatus.CRITICAL if armed else SystemStatus.STANDBY
    if armed and not (landed and phase == "idle"):
        return SystemStatus.ACTIVE
    return SystemStatus.STANDBY


def telemetry(*, t: float, est, truth, state, armed: bool, mode, phase: str, landed: bool, failsafes,
              home, range_m: float, prearm: bool, fence_enabled: bool, executor, mission_count: int,
              crashed: bool = False) -> Telemetry:
    """The GCS's snapshot: estimated state, battery, motors, canister sensors, mission progress."""
    tr = truth
    vbus = float(tr.battery_voltage)
    ex = executor
    vel = tuple(est.vel.tolist())
    wind = tr.wind.tolist()
    va0, va1, va2 = vel[0] - wind[0], vel[1] - wind[1], vel[2] - wind[2]
    mv = tr.motor_voltages.tolist()
    return Telemetry(
        time_s=t, armed=armed, mode=mode, landed_state=landed_state(landed, armed, phase),
        system_status=system_status(armed, landed, phase, failsafes, crashed),
        pos_enu=tuple(est.pos.tolist()), vel_enu=vel,
        euler=tuple(est.euler.tolist()), omega_body=tuple(est.omega.tolist()),
        accel_body=tuple(tr.specific_force.tolist()), home_enu=home,
        battery_voltage=vbus, battery_current=float(tr.battery_current),
        battery_remaining=float(tr.battery_soc), battery_consumed_mah=float(tr.charge_drawn_mah),
        battery_energy_wh=float(tr.energy_drawn_wh),
        motor_voltages=tuple(mv) if armed else (0.0,) * 4,
        motor_max_voltage=vbus, rotor_speeds=tuple(state.rotor_speeds.tolist()),
        range_down=range_m, rangefinder_max=RANGEFINDER_MAX,
        airspeed=math.sqrt(va0 * va0 + va1 * va1 + va2 * va2), groundspeed=math.hypot(vel[0], vel[1]),
        throttle=min(1.0, max(0.0, (mv[0] + mv[1] + mv[2] + mv[3]) / 4.0 / max(vbus, 1e-3))) if armed else 0.0,
        sensors_healthy={"gyro": True, "accel": True, "mag": True, "baro": True, "gps": t >= GPS_READY_S,
                         "rangefinder": True, "battery": "battery_critical" not in failsafes,
                         "prearm": prearm, "geofence_enabled": fence_enabled},
        load_pos_enu=tuple(tr.load_pos.tolist()), load_vel_enu=tuple(tr.load_vel.tolist()),
        cable_tension=float(tr.tension), swing_angle=float(tr.cable_angle), cable_taut=bool(tr.taut),
        submerged_fraction=float(tr.submerged_fraction), fill_ml=float(tr.fill_ml),
        mission_current=ex.current_seq if ex is not None else 0,
        mission_count=mission_count,
        mission_state=ex.state if ex is not None else "none",
        sample_phase=ex.sample_phase if ex is not None else "",
        failsafes=tuple(sorted(failsafes)),
    )


def nav_state(*, t: float, est, truth, home, armed: bool, landed: bool, range_m: float,
              max_liftable_fill_ml: float) -> NavState:
    """The mission executor's view: position, rangefinder, cable, canister sensors, battery."""
    tr = truth
    load_pos = tuple(tr.load_pos.tolist())
    surface = tr.water_surface
    return NavState(
        time_s=t, pos_enu=tuple(est.pos.tolist()), vel_enu=tuple(est.vel.tolist()),
        yaw=float(est.euler[2]), home_enu=home, armed=armed, landed=landed,
        range_down=range_m, swing_angle=float(tr.cable_angle), cable_tension=float(tr.tension),
        cable_taut=bool(tr.taut), load_pos_enu=load_pos,
        load_submerged_fraction=float(tr.submerged_fraction),
        load_immersion_depth=max(0.0, surface - load_pos[2]) if not math.isnan(surface) else 0.0,
        fill_ml=float(tr.fill_ml), battery_voltage=float(tr.battery_voltage),
        max_liftable_fill_ml=max_liftable_fill_ml,
    )
