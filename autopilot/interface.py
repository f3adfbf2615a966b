"""The seam between the flight controller (``autopilot``) and the MAVLink bridge (``gcs_bridge``).

Everything here is SI and in the project's frames: local **ENU** metres relative to the EKF origin
(which is also the initial home), body **FLU**, ZYX Euler angles (phi, theta, psi) in radians with
psi measured from East towards North. ``gcs_bridge`` converts to NED/FRD, degE7, cm, mrad.

The bridge only talks to a :class:`VehicleAPI`; it never touches the plant or the controllers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple, Protocol, Sequence

from autopilot.modes import Mode
from mission.status import Event, Result




class LandedState(str, Enum):
    ON_GROUND = "ON_GROUND"
    IN_AIR = "IN_AIR"
    TAKEOFF = "TAKEOFF"
    LANDING = "LANDING"


class SystemStatus(str, Enum):
    STANDBY = "STANDBY"   # on the ground, disarmed or idle
    ACTIVE = "ACTIVE"     # flying
    CRITICAL = "CRITICAL"  # a failsafe is active
    EMERGENCY = "EMERGENCY"  # crashed (ditched, tipped over): motors stopped




class MagCalState(NamedTuple):
    """One compass's onboard calibration, as MAG_CAL_PROGRESS / MAG_CAL_REPORT carry it: ``status`` a
    :class:`autopilot.calibration.MagStatus` value; offsets in mGauss (COMPASS_OFS_* units)."""

    compass_id: int
    cal_mask: int
    status: str
    attempt: int
    completion_pct: float
    autosaved: bool
    fitness: float
    offsets: tuple


class FenceStatus(NamedTuple):
    """The geofence as the GCS sees it (SYS_STATUS's geofence bits, FENCE_STATUS): FENCE_TYPE bit masks
    of the fences ``present`` (configured and existing), ``enabled`` (and on) and ``breached``; the
    breaches counted since boot; when the present breach began (s); FENCE_ACTION (0: report only)."""

    present: int = 0
    enabled: int = 0
    breached: int = 0
    breach_count: int = 0
    breach_time_s: float = 0.0
    action: int = 0


class WinchStatus(NamedTuple):
    """The winch as WINCH_STATUS tells it (:mod:`autopilot.winch`): the line out (m) and its speed (m/s,
    payout positive), the cable's tension (N); ``healthy`` (not stalled), ``fully_retracted`` (the line
    at the drum's shortest), ``moving`` (the brake off), ``driven`` (the motor drives the drum: not
    RELAXED); the control mode ("relaxed", "position", "rate"), its target length (m, NaN: none) and
    the rate it commands (m/s)."""

    line_length: float
    line_speed: float
    tension: float
    healthy: bool
    fully_retracted: bool
    moving: bool
    driven: bool
    mode: str
    length_desired: float
    rate_desired: float


@dataclass(frozen=True)
class Telemetry:
    """A snapshot of the vehicle for the bridge: estimated (what a real autopilot knows)."""

    time_s: float                       # simulation time since boot
    armed: bool
    mode: Mode
    landed_state: LandedState
    system_status: SystemStatus
    pos_enu: tuple[float, float, float]  # m, from origin
    vel_enu: tuple[float, float, float]  # m/s
    euler: tuple[float, float, float]    # phi, theta, psi (rad) ENU/FLU convention
    omega_body: tuple[float, float, float]  # p, q, r (rad/s) FLU
    accel_body: tuple[float, float, float]  # specific force, m/s^2 FLU (what an IMU reads)
    home_enu: tuple[float, float, float]
    battery_voltage: float               # V
    battery_current: float               # A (drawn)
    battery_remaining: float             # 0..1
    battery_consumed_mah: float
    battery_energy_wh: float
    motor_voltages: tuple[float, float, float, float]   # V, our numbering (1 front, 2 right, 3 rear, 4 left)
    motor_max_voltage: float             # V available (battery terminal voltage)
    rotor_speeds: tuple[float, float, float, float]     # rad/s
    range_down: float                    # m, downward rangefinder to ground or water (nan = out of range)
    rangefinder_max: float               # m
    airspeed: float                      # m/s (relative to the wind)
    groundspeed: float                   # m/s
    throttle: float                      # 0..1
    sensors_healthy: dict[str, bool]     # gyro, accel, mag, baro, gps, rangefinder, battery, prearm
    # canister (truth: it is a separate "component" whose sensors we trust)
    load_pos_enu: tuple[float, float, float]
    load_vel_enu: tuple[float, float, float]
    cable_tension: float                 # N
    swing_angle: float                   # rad from vertical
    cable_taut: bool
    submerged_fraction: float            # 0..1
    fill_ml: float
    # mission progress
    mission_current: int                 # seq, ArduPilot numbering (0 = home)
    mission_count: int                   # number of items including home
    mission_state: str                   # "none" | "not_started" | "active" | "paused" | "complete"
    sample_phase: str                    # "" or the SAMPLE item's phase name
    failsafes: tuple[str, ...] = ()      # active failsafe names
    servo_outputs: tuple[int, ...] = ()  # PWM us of servo channels 1..16 set by DO_SET_SERVO (0: not driven;
                                         # 1..4 are the motors: motor_voltages)
    mag_cal: tuple = ()                  # MagCalState of each compass being (or just) calibrated
    # RC input (autopilot.rc: a GCS's overrides over SITL's idle receiver)
    rc_pulses: tuple[float, ...] = ()    # s, the pulse width read on each channel 1..16 (0 = no pulses)
    rc_rssi: float = math.nan            # receiver signal 0..1 (nan: no RSSI source, as SITL)
    # what the controllers aim at
    attitude_target: tuple[float, float, float] = (0.0, 0.0, 0.0)  # phi, theta, psi desired (rad, ENU/FLU)
    nav_target_enu: tuple[float, float, float] | None = None   # m, the navigation target (None: none)
    nav_reference_enu: tuple[float, float, float] | None = None  # m, its input-shaped reference (tracked now)
    wind_enu: tuple[float, float, float] = (0.0, 0.0, 0.0)    # m/s, the air's velocity at the vehicle (truth)
    # the navigation filter's report (autopilot.ekf.NavStatus: EKF flags and test ratios, the GPS's fix and
    # reading, the barometer's and compass's health); None: a snapshot made without one (all healthy)
    navigation: object = None
    fence: FenceStatus = FenceStatus()   # the geofence (autopilot.fence)
    winch: WinchStatus | None = None     # the winch (autopilot.winch); None: none (WINCH_TYPE 0)


@dataclass(frozen=True)
class AttitudeTarget:
    """GUIDED attitude target (SET_ATTITUDE_TARGET): roll ``phi`` and pitch ``theta`` (rad, ENU/FLU),
    yaw ``psi`` (rad, ENU; None: not controlled) or ``yaw_rate`` (rad/s), and ``thrust`` 0..1 read
    as ArduCopter reads it (a climb rate: 0.5 holds the altitude)."""

    phi: float
    theta: float
    psi: float | None
    thrust: float
    yaw_rate: float | None = None


@dataclass(frozen=True)
class PositionTarget:
    """GUIDED target (SET_POSITION_TARGET_*): any field ``None`` means "not controlled"."""

    pos_enu: tuple[float, float, float] | None = None
    vel_enu: tuple[float, float, float] | None = None
    yaw: float | None = None            # psi, rad (ENU convention)
    yaw_rate: float | None = None       # rad/s about +Z (ENU)


class VehicleAPI(Protocol):
    """What ``gcs_bridge`` may call. Every method returns at once; effects show in telemetry."""

    params: "object"  # autopilot.params.ParamStore

    def telemetry(self) -> Telemetry: ...

    def arm(self, force: bool = False) -> Result: ...

    def disarm(self, force: bool = False) -> Result: ...

    def set_mode(self, mode: Mode) -> Result: ...

    def takeoff(self, alt_m: float) -> Result:
        """Climb to ``alt_m`` above home (GUIDED, armed). Refused otherwise, with a reason."""
        ...

    def land(self) -> Result: ...

    def rtl(self) -> Result: ...

    def set_position_target(self, target: PositionTarget) -> Result:
        """GUIDED position/velocity target; refused outside GUIDED."""
        ...

    def reposition(self, pos_enu: tuple[float, float, float], yaw: float | None = None) -> Result:
        """MAV_CMD_DO_REPOSITION: switch to GUIDED if needed and fly to ``pos_enu``."""
        ...

    def set_speed(self, speed_mps: float) -> Result: ...

    def set_home(self, pos_enu: tuple[float, float, float] | None) -> Result:
        """None = use the current position."""
        ...

    # Missions: items as :class:`mission.items.MissionItem`; seq 0 is home (ArduPilot).
    def check_mission(self, items: Sequence["object"]) -> Result:
        """Validate a whole uploaded mission (before it replaces the stored one)."""
        ...

    def set_mission(self, items: Sequence["object"]) -> Result: ...

    def get_mission(self) -> list: ...

    def mission_start(self, first: int = 0, last: int = 0) -> Result: ...

    def set_mission_current(self, seq: int) -> Result: ...

    def set_attitude_target(self, target: AttitudeTarget) -> Result:
        """GUIDED attitude target (ArduCopter's angle control); refused outside GUIDED."""
        ...

    # Yaw, outputs, payload (as commands and as the mission's DO items).
    def set_yaw(self, yaw: float, rate: float = 0.0, turn: int = 0, relative: bool = False) -> Result:
        """CONDITION_YAW (:class:`mission.nav.YawRequest`'s fields: ENU rad, rad/s, +1 anticlockwise)."""
        ...

    def set_roi(self, point: tuple[float, float] | None) -> Result:
        """DO_SET_ROI_LOCATION / DO_SET_ROI: face (east, north) m; None: DO_SET_ROI_NONE."""
        ...

    def set_servo(self, channel: int, pwm: int) -> Result: ...

    def repeat_servo(self, channel: int, pwm: int, count: int, cycle_s: float) -> Result: ...

    def set_relay(self, relay: int, state: float) -> Result: ...

    def repeat_relay(self, relay: int, count: int, cycle_s: float) -> Result: ...

    def gripper(self, action: float) -> Result:
        """DO_GRIPPER: 0 release (the canister is let go), 1 grab."""
        ...

    def do_winch(self, instance: float, action: float, length: float, rate: float,
                 component: bool = False) -> Result:
        """DO_WINCH's params 1-4 (:mod:`mission.winch`: ArduCopter's reading), addressed to the autopilot
        or (``component``) to the winch component, which takes more actions; refused with the reason."""
        ...

    def land_start(self) -> Result:
        """DO_LAND_START: fly the mission from its nearest DO_LAND_START, in AUTO_RTL."""
        ...

    # On the ground: checks, calibrations, the motor test, parameters, the restart.
    def run_prearm_checks(self) -> Result:
        """MAV_CMD_RUN_PREARM_CHECKS: the pre-arm checks said (not arming)."""
        ...

    def calibrate(self, what: str) -> Result:
        """PREFLIGHT_CALIBRATION: "gyro", "baro", "level" or "accel_simple"."""
        ...

    def start_mag_cal(self, mask: int, retry: bool, autosave: bool, delay_s: float, autoreboot: bool) -> Result: ...

    def accept_mag_cal(self, mask: int) -> Result: ...

    def cancel_mag_cal(self, mask: int) -> Result: ...

    def motor_test(self, motor: int, throttle: float, timeout_s: float, count: int) -> Result:
        """DO_MOTOR_TEST: spin ``motor`` (test order, 1..4) at ``throttle`` (0..1) for ``timeout_s``."""
        ...

    def reset_parameters(self) -> Result:
        """PREFLIGHT_STORAGE param1 = 2: the stored parameters erased; the defaults at the next start."""
        ...

    def reboot(self) -> Result:
        """PREFLIGHT_REBOOT_SHUTDOWN param1 = 1: a restart of the vehicle (``reboot_requested``)."""
        ...

    def inject_fault(self, name: str, value, source: str) -> Result:
        """A named fault (``autopilot.faults.FAULTS``: "gps" "off", "motor" {...}) from ``source`` (for the
        log): its SIM_* parameters set; refused with the reason if the value is not one."""
        ...

    def gcs_heartbeat(self, sysid: int) -> None:
        """A GCS heartbeat arrived (the bridge calls this; the vehicle runs the GCS failsafe)."""
        ...

    def gcs_link_lost(self) -> None:
        """The bridge judged the GCS link lost (timeout counted in the GCS's clock, see docs)."""
        ...

    def drain_events(self) -> list["Event"]:
        """Events since the last call, in order (status texts, mission item reached, ...)."""
        ...
