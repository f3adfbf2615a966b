"""What the vehicle knows at one navigation tick, assembled for its two readers: the GCS bridge
(:func:`telemetry`, a :class:`autopilot.interface.Telemetry`) and the mission executor
(:func:`nav_state`, a :class:`mission.executor.NavState`).

Pure functions of the estimate (``est``: what a real autopilot knows), the plant outputs at the tick
(``truth``: the canister's own sensors, the battery, the motors) and the vehicle's status. SI units,
local ENU metres, radians.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.arming import BOOT_READY_S
from autopilot.flight import Phase
from autopilot.interface import LandedState, SystemStatus, Telemetry
from autopilot.landing import RANGEFINDER_MAX, range_down
from mission.nav import NavState

# s of simulation time until the GPS reports healthy: the instant the estimator counts as converged (the
# pre-arm check; the bridge's EKF_STATUS_REPORT reports convergence from the GPS health)
GPS_READY_S = BOOT_READY_S


def landed_state(landed: bool, armed: bool, phase: str) -> LandedState:
    """EXTENDED_SYS_STATE's landed state, as ArduCopter's (``GCS_MAVLINK_Copter::landed_state`` over its land
    detector, which counts a disarmed vehicle as landed): disarmed is ON_GROUND wherever the vehicle lies
    (a ditched quad on the pond's bottom too, not IN_AIR)."""
    if landed or not armed:
        return LandedState.TAKEOFF if (armed and phase == Phase.TAKEOFF) else LandedState.ON_GROUND
    if phase == Phase.TAKEOFF:
        return LandedState.TAKEOFF
    if phase == Phase.LAND:
        return LandedState.LANDING
    return LandedState.IN_AIR


def system_status(armed: bool, landed: bool, phase: str, failsafes, crashed: bool = False) -> SystemStatus:
    """EMERGENCY once crashed; CRITICAL while a failsafe is active (a lost GCS link only counts in flight)."""
    if crashed:
        return SystemStatus.EMERGENCY
    if set(failsafes) - {"gcs"} or ("gcs" in failsafes and armed and not landed):
        return SystemStatus.CRITICAL if armed else SystemStatus.STANDBY
    if armed and not (landed and phase == Phase.IDLE):
        return SystemStatus.ACTIVE
    return SystemStatus.STANDBY


def telemetry(*, t: float, est, truth, state, armed: bool, mode, phase: str, landed: bool, failsafes,
              home, quad_z: float, prearm: bool, fence_enabled: bool, executor, mission_count: int,
              crashed: bool = False, servo_outputs: tuple = (), mag_cal: tuple = (),
              rc_pulses: tuple = (), shaper=None, control=None, level: bool = False, navigation=None,
              accel_offset=None, fence=None, winch=None) -> Telemetry:
    """The GCS's snapshot: estimated state, battery, motors, canister sensors, mission progress.

    ``est`` (the estimate), ``truth`` (the plant's outputs) and ``state`` are read-only and kept;
    the vehicle's status is copied now (``failsafes`` too: the set it passes goes on changing). The
    fields computed from the three are computed on their first read (:class:`_Telemetry`): a poll
    that sends only the attitude reads six of them. ``quad_z``: the quad's true height now (m), for
    the rangefinder (:func:`range_down`); ``rc_pulses`` the receiver's (s); ``shaper`` the navigation
    target shaper and ``control`` the controller's last output (None: it did not run), copied now
    (:func:`targets`); ``level``: a level-attitude mode is flying (no position target); ``navigation``
    the navigation filter's report (:class:`autopilot.ekf.NavStatus`: the GPS's fix and reading, the
    sensors' health), ``accel_offset`` the accelerometer's added noise (m/s^2, SIM_ACC1_RND; None); ``fence``
    the geofence's :class:`autopilot.interface.FenceStatus`, ``winch`` the winch's
    :class:`autopilot.interface.WinchStatus` (None: no winch)."""
    ex = executor
    fs = tuple(sorted(failsafes))
    tel = _Telemetry.__new__(_Telemetry)
    d = tel.__dict__
    d["_src"] = _Sources(t, est, truth, state, armed, phase, landed, frozenset(fs), quad_z, prearm, fence_enabled,
                         bool(crashed), accel_offset)
    d["navigation"] = navigation
    d["time_s"], d["armed"], d["mode"], d["home_enu"] = t, armed, mode, home
    d["rangefinder_max"] = RANGEFINDER_MAX
    d["mission_current"] = ex.current_seq if ex is not None else 0
    d["mission_count"] = mission_count
    d["mission_state"] = ex.state if ex is not None else "none"
    d["sample_phase"] = ex.sample_phase if ex is not None else ""
    d["failsafes"] = fs
    d["servo_outputs"], d["mag_cal"] = servo_outputs, mag_cal
    d["rc_pulses"], d["rc_rssi"] = tuple(rc_pulses), math.nan
    d["attitude_target"], d["nav_target_enu"], d["nav_reference_enu"] = targets(
        est, shaper, control, armed and not level and phase != Phase.IDLE)
    d["wind_enu"] = tuple(truth.wind.tolist())
    if fence is not None:
        d["fence"] = fence
    if winch is not None:
        d["winch"] = winch
    return tel


def targets(est, shaper, control, navigating: bool):
    """(desired attitude, navigation target, its shaped reference) now, copied: the controller's desired
    attitude (rad; the estimate's attitude when the controller did not run, as ArduCopter's attitude
    target follows the vehicle on the ground), and while ``navigating`` the shaper's goal and reference
    (m, ENU; None otherwise)."""
    att = tuple(control.attitude_d.tolist()) if control is not None else tuple(est.euler.tolist())
    if not navigating or shaper is None:
        return att, None, None
    return att, tuple(float(v) for v in shaper.goal), tuple(float(v) for v in shaper.ref)


class _Sources(NamedTuple):
    """What a snapshot's computed fields are computed from: read-only objects and copied values."""

    t: float
    est: object            # autopilot.control.base.Estimate
    truth: object          # physics.plant.Outputs at the navigation tick
    state: object          # physics.State now
    armed: bool
    phase: str
    landed: bool
    failsafes: frozenset
    quad_z: float
    prearm: bool
    fence_enabled: bool
    crashed: bool
    accel_offset: object     # m/s^2 added to the accelerometer (SIM_ACC1_RND), or None


def _mv(tel) -> list:
    return tel._src.truth.motor_voltages.tolist()


def throttle(armed: bool, motor_voltages, battery_voltage: float) -> float:
    """The throttle (0..1) a GCS shows: the mean motor voltage over the battery's (V), 0 disarmed."""
    if not armed:
        return 0.0
    mv = motor_voltages
    return min(1.0, max(0.0, (mv[0] + mv[1] + mv[2] + mv[3]) / 4.0 / max(battery_voltage, 1e-3)))


def _throttle(tel) -> float:
    return throttle(tel.armed, _mv(tel), tel.battery_voltage) if tel.armed else 0.0


def _airspeed(tel) -> float:
    vel, wind = tel.vel_enu, tel._src.truth.wind.tolist()
    va0, va1, va2 = vel[0] - wind[0], vel[1] - wind[1], vel[2] - wind[2]
    return math.sqrt(va0 * va0 + va1 * va1 + va2 * va2)


def _sensors(tel) -> dict:
    src = tel._src
    nav = tel.navigation
    gps = src.t >= GPS_READY_S if nav is None else nav.gps_fix >= 3
    mag, baro = (True, True) if nav is None else (nav.mag_ok, nav.baro_ok)
    return {"gyro": True, "accel": True, "mag": mag, "baro": baro, "gps": gps,
            "rangefinder": True, "battery": "battery_critical" not in src.failsafes,
            "prearm": src.prearm, "geofence_enabled": src.fence_enabled}


def _accel(tel) -> tuple:
    """What the accelerometer reads (body, m/s^2): the plant's specific force, with SIM_ACC1_RND's noise."""
    a = tuple(tel._src.truth.specific_force.tolist())
    off = tel._src.accel_offset
    return a if off is None else (a[0] + off[0], a[1] + off[1], a[2] + off[2])


def _range(tel) -> float:
    src = tel._src
    eul = src.est.euler
    return range_down(src.quad_z, float(src.truth.ground_z), eul[0], eul[1])


def _vec(source: str, name: str):
    """A computed field: the tuple of ``name`` of the source ``source`` ("est", "truth", "state")."""
    return lambda tel: tuple(getattr(getattr(tel._src, source), name).tolist())


def _truth(name: str, kind=float):
    """A computed field: the plant output ``name`` as a ``kind``."""
    return lambda tel: kind(getattr(tel._src.truth, name))


# The computed fields of a snapshot: name -> f(the snapshot) (its sources: ``_src``, a _Sources).
_COMPUTED = {
    "landed_state": lambda tel: landed_state(tel._src.landed, tel.armed, tel._src.phase),
    "system_status": lambda tel: system_status(tel.armed, tel._src.landed, tel._src.phase, tel._src.failsafes,
                                               tel._src.crashed),
    "pos_enu": _vec("est", "pos"), "vel_enu": _vec("est", "vel"), "euler": _vec("est", "euler"),
    "omega_body": _vec("est", "omega"), "accel_body": lambda tel: _accel(tel),
    "battery_voltage": _truth("battery_voltage"), "battery_current": _truth("battery_current"),
    "battery_remaining": _truth("battery_soc"), "battery_consumed_mah": _truth("charge_drawn_mah"),
    "battery_energy_wh": _truth("energy_drawn_wh"),
    "motor_voltages": lambda tel: tuple(_mv(tel)) if tel.armed else (0.0,) * 4,
    "motor_max_voltage": lambda tel: tel.battery_voltage,
    "rotor_speeds": _vec("state", "rotor_speeds"),
    "range_down": _range, "airspeed": _airspeed,
    "groundspeed": lambda tel: math.hypot(tel.vel_enu[0], tel.vel_enu[1]),
    "throttle": _throttle, "sensors_healthy": _sensors,
    "load_pos_enu": _vec("truth", "load_pos"), "load_vel_enu": _vec("truth", "load_vel"),
    "cable_tension": _truth("tension"), "swing_angle": _truth("cable_angle"), "cable_taut": _truth("taut", bool),
    "submerged_fraction": _truth("submerged_fraction"), "fill_ml": _truth("fill_ml"),
}


class _Telemetry(Telemetry):
    """A :class:`Telemetry` made by :func:`telemetry`: the fields in :data:`_COMPUTED` are computed on
    their first read (then kept) from the sources it holds. Read-only as any Telemetry; ``asdict``,
    ``==`` (with another snapshot), ``repr`` and ``dataclasses.replace`` read every field."""

    def __getattr__(self, name: str):
        fn = _COMPUTED.get(name)
        if fn is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        v = self.__dict__[name] = fn(self)
        return v


def nav_state(*, t: float, est, truth, home, armed: bool, landed: bool, range_m: float,
              max_liftable_fill_ml: float, load_attached: bool = True) -> NavState:
    """The mission executor's view: position, rangefinder, cable, canister sensors, battery;
    ``load_attached`` False: the canister reports itself off the cable."""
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
        max_liftable_fill_ml=max_liftable_fill_ml, load_attached=load_attached,
    )
