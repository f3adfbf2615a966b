"""A kinematic FakeVehicle implementing autopilot.interface.VehicleAPI (plus advance/time_s/origin),
for testing the MAVLink bridge without the real flight stack.

Behaviour (ArduCopter-like, simplified): arms only in GUIDED (or a manual mode) and on the ground;
NAV_TAKEOFF climbs at 1 m/s; a GUIDED target or reposition is flown in a straight line at the set
speed; LAND descends at 0.5 m/s and disarms on touchdown; RTL climbs/returns/lands.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

from autopilot.modes import Mode, mode_class
from autopilot.modes.base import Unavailable
from autopilot.interface import LandedState, PositionTarget, SystemStatus, Telemetry
from mission.status import Event, Result
from autopilot.params import ParamStore
from mission.items import Cmd, MissionItem
from physics.geo import LocalFrame

KNOWN_CMDS = {int(c) for c in Cmd}


class FakeVehicle:
    def __init__(self, state_dir: str | Path | None = None, home=(47.397742, 8.545594, 488.0),
                 armable: bool = True):
        d = Path(state_dir) if state_dir else Path(tempfile.mkdtemp(prefix="fakeveh-"))
        self.params = ParamStore(path=d / "params.json")
        self.origin = LocalFrame(*home)
        self.time_s = 0.0
        self.armed = False
        self.mode = Mode.STABILIZE
        self.pos = [0.0, 0.0, 0.0]
        self.vel = [0.0, 0.0, 0.0]
        self.psi = math.pi / 2  # facing north
        self.home = (0.0, 0.0, 0.0)
        self.target: tuple[float, float, float] | None = None
        self.target_vel = None
        self.speed = 3.0
        self.landing = False
        self.armable = armable
        self.mission: list[MissionItem] = []
        self.mission_current = 0
        self.mission_state = "none"
        self.events: list[Event] = []
        self.calls: list[tuple] = []
        self.gcs_beats: list[int] = []
        self.gcs_lost = 0
        self.failsafes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ simulation
    def advance(self, dt: float) -> None:
        self.time_s += dt
        p = self.pos
        if self.landing:
            p[2] = max(0.0, p[2] - 0.5 * dt)
            self.vel = [0.0, 0.0, -0.5 if p[2] > 0 else 0.0]
            if p[2] <= 0.0:
                self.landing = False
                self.target = None
                if self.armed:
                    self.armed = False
                    self.events.append(Event("disarmed", "Disarming motors", 6))
            return
        if self.target_vel is not None and self.target is None:
            for i in range(3):
                p[i] += self.target_vel[i] * dt
            p[2] = max(0.0, p[2])
            self.vel = list(self.target_vel)
            return
        if self.target is not None and self.armed:
            d = [t - c for t, c in zip(self.target, p)]
            dist = math.sqrt(sum(x * x for x in d))
            step = self.speed * dt
            if dist <= step or dist < 1e-9:
                self.pos = list(self.target)
                self.vel = [0.0, 0.0, 0.0]
                if self.mode == Mode.RTL:
                    self.landing = True
            else:
                self.pos = [c + x / dist * step for c, x in zip(p, d)]
                self.vel = [x / dist * self.speed for x in d]
        else:
            self.vel = [0.0, 0.0, 0.0]

    # ------------------------------------------------------------------ VehicleAPI
    def telemetry(self) -> Telemetry:
        on_ground = self.pos[2] <= 0.01 and not (self.armed and self.target and self.target[2] > 0)
        if self.landing:
            ls = LandedState.LANDING
        elif on_ground:
            ls = LandedState.ON_GROUND
        else:
            ls = LandedState.IN_AIR
        v = 12.4 - 0.001 * self.time_s
        mv = 6.0 if self.armed else 0.0
        return Telemetry(
            time_s=self.time_s, armed=self.armed, mode=self.mode, landed_state=ls,
            system_status=SystemStatus.ACTIVE if self.armed else SystemStatus.STANDBY,
            pos_enu=tuple(self.pos), vel_enu=tuple(self.vel), euler=(0.0, 0.0, self.psi),
            omega_body=(0.0, 0.0, 0.0), accel_body=(0.0, 0.0, 9.80665), home_enu=self.home,
            battery_voltage=v, battery_current=10.0 if self.armed else 0.5, battery_remaining=0.9,
            battery_consumed_mah=100.0, battery_energy_wh=1.1, motor_voltages=(mv, mv, mv, mv),
            motor_max_voltage=v, rotor_speeds=(0.0,) * 4, range_down=self.pos[2] + 0.1, rangefinder_max=40.0,
            airspeed=0.0, groundspeed=math.hypot(self.vel[0], self.vel[1]), throttle=0.5 if self.armed else 0.0,
            sensors_healthy={"gyro": True, "accel": True, "mag": True, "baro": True, "gps": True,
                             "rangefinder": True, "battery": True, "prearm": self.armable},
            load_pos_enu=(self.pos[0], self.pos[1], max(0.0, self.pos[2] - 2.0)),
            load_vel_enu=tuple(self.vel), cable_tension=1.0, swing_angle=0.01, cable_taut=True,
            submerged_fraction=0.0, fill_ml=0.0, mission_current=self.mission_current,
            mission_count=len(self.mission), mission_state=self.mission_state, sample_phase="",
            failsafes=self.failsafes)

    def _note(self, *call):
        self.calls.append(call)

    @property
    def landed(self) -> bool:
        return self.pos[2] <= 0.01

    def arm(self, force: bool = False) -> Result:
        self._note("arm", force)
        if self.armed:
            return Result.accepted()
        if not force:
            if not self.armable:
                return Result.denied("PreArm: not ready")
            if self.mode not in (Mode.GUIDED, Mode.STABILIZE, Mode.ALT_HOLD, Mode.LOITER):
                return Result.denied(f"Arm: mode {self.mode.value} not armable")
            if not self.landed:
                return Result.denied("Arm: not landed")
        self.armed = True
        self.events.append(Event("armed", "Arming motors", 6))
        return Result.accepted()

    def disarm(self, force: bool = False) -> Result:
        self._note("disarm", force)
        if not self.landed and not force:
            return Result.denied("Disarm: flying")
        self.armed = False
        self.target = None
        self.events.append(Event("disarmed", "Disarming motors", 6))
        return Result.accepted()

    def set_mode(self, mode: Mode) -> Result:
        self._note("set_mode", mode)
        if self.mode == mode:
            return Result.accepted()
        cls = mode_class(mode)
        if issubclass(cls, Unavailable):        # the registry's refusal (the vehicle's own)
            return cls().enter(self)
        if mode == Mode.AUTO and not self.mission:
            return Result.denied("Mode change to AUTO failed: no mission")
        self.mode = mode
        self.landing = False
        if mode == Mode.LAND:
            self.landing = True
        elif mode == Mode.RTL:
            self.target = (self.home[0], self.home[1], max(self.pos[2], 10.0))
        self.events.append(Event("mode", "", 6))
        return Result.accepted()

    def takeoff(self, alt_m: float) -> Result:
        self._note("takeoff", alt_m)
        if self.mode != Mode.GUIDED:
            return Result.denied("Takeoff: not in GUIDED")
        if not self.armed:
            return Result.denied("Takeoff: not armed")
        if not self.landed:
            return Result.denied("Takeoff: already flying")
        if not (0.0 < alt_m <= 100.0):
            return Result.denied("Takeoff: bad altitude")
        self.target = (self.pos[0], self.pos[1], self.home[2] + alt_m)
        return Result.accepted()

    def land(self) -> Result:
        self._note("land")
        return self.set_mode(Mode.LAND)

    def rtl(self) -> Result:
        self._note("rtl")
        return self.set_mode(Mode.RTL)

    def set_position_target(self, target: PositionTarget) -> Result:
        self._note("set_position_target", target)
        if self.mode != Mode.GUIDED:
            return Result.denied("Target refused: not GUIDED")
        if target.pos_enu is not None:
            self.target = tuple(target.pos_enu)
            self.target_vel = None
        elif target.vel_enu is not None:
            self.target = None
            self.target_vel = tuple(target.vel_enu)
        if target.yaw is not None:
            self.psi = target.yaw
        return Result.accepted()

    def reposition(self, pos_enu, yaw=None) -> Result:
        self._note("reposition", pos_enu, yaw)
        if not self.armed:
            return Result.denied("Reposition: not armed")
        if self.mode != Mode.GUIDED:
            self.set_mode(Mode.GUIDED)
        self.target = tuple(pos_enu)
        if yaw is not None:
            self.psi = yaw
        return Result.accepted()

    def set_speed(self, speed_mps: float) -> Result:
        self._note("set_speed", speed_mps)
        if not (0.1 <= speed_mps <= 20.0):
            return Result.denied("Speed out of range")
        self.speed = speed_mps
        return Result.accepted()

    def set_home(self, pos_enu) -> Result:
        self._note("set_home", pos_enu)
        self.home = tuple(self.pos) if pos_enu is None else tuple(pos_enu)
        return Result.accepted()

    def check_mission(self, items) -> Result:
        self._note("check_mission", len(items))
        for i, it in enumerate(items):
            if it.seq != i:
                return Result(False, f"item {i} has seq {it.seq}", "invalid_sequence")
            if it.command not in KNOWN_CMDS:
                return Result(False, f"item {i}: command {it.command} not supported", "unsupported")
            if it.command == Cmd.NAV_TAKEOFF and it.z <= 0:
                return Result(False, f"item {i}: takeoff altitude must be > 0", "invalid_param7")
        return Result.accepted()

    def set_mission(self, items) -> Result:
        self._note("set_mission", len(items))
        self.mission = list(items)
        self.mission_current = 1 if len(items) > 1 else 0
        self.mission_state = "not_started" if items else "none"
        return Result.accepted()

    def get_mission(self) -> list:
        return list(self.mission)

    def set_fence(self, items) -> Result:        # (the real vehicle's checks: tests/autopilot/test_fence.py)
        self._note("set_fence", len(items))
        self.fence = list(items)
        return Result.accepted()

    def get_fence(self) -> list:
        return list(getattr(self, "fence", []))

    def set_rally(self, items) -> Result:
        self._note("set_rally", len(items))
        self.rally = list(items)
        return Result.accepted()

    def get_rally(self) -> list:
        return list(getattr(self, "rally", []))

    def mission_start(self, first: int = 0, last: int = 0) -> Result:
        self._note("mission_start", first, last)
        if len(self.mission) < 2:
            return Result.denied("Mission start: no mission")
        if not self.armed:
            return Result.denied("Mission start: not armed")
        self.mode = Mode.AUTO
        self.mission_state = "active"
        self.events.append(Event("mode"))
        return Result.accepted()

    def set_mission_current(self, seq: int) -> Result:
        self._note("set_mission_current", seq)
        if not (0 <= seq < max(1, len(self.mission))):
            return Result.denied(f"Mission item {seq} does not exist")
        self.mission_current = seq
        self.events.append(Event("mission_current", seq=seq))
        return Result.accepted()

    def gcs_heartbeat(self, sysid: int) -> None:
        self.gcs_beats.append(sysid)

    def gcs_link_lost(self) -> None:
        self.gcs_lost += 1

    def rc_override(self, pulses) -> Result:
        """RC input from the GCS (channel -> s, 0 releases), kept in ``rc`` (channel -> s) and ``calls``."""
        self._note("rc_override", dict(pulses))
        if float(self.params["RC_OVERRIDE_TIME"]) == 0.0:
            return Result.denied("RC override ignored: RC_OVERRIDE_TIME is 0 (overrides disabled)")
        self.rc = {**getattr(self, "rc", {}), **pulses}
        return Result.accepted()

    def rc_override_timeout(self, channels) -> None:
        self._note("rc_override_timeout", tuple(channels))

    def drain_events(self) -> list[Event]:
        ev, self.events = self.events, []
        return ev

    # ------------------------------------------------------------------ the actions, on the ground
    def set_attitude_target(self, target) -> Result:
        self._note("set_attitude_target", target)
        if self.mode != Mode.GUIDED:
            return Result.denied("Attitude target ignored: needs GUIDED mode")
        return Result.accepted()

    def set_yaw(self, yaw, rate=0.0, turn=0, relative=False) -> Result:
        self._note("set_yaw", yaw, rate, turn, relative)
        self.psi = self.psi + yaw if relative else yaw
        return Result.accepted()

    def set_roi(self, point) -> Result:
        self._note("set_roi", point)
        return Result.accepted()

    def set_servo(self, channel, pwm) -> Result:
        self._note("set_servo", channel, pwm)
        return Result.accepted() if channel > 4 else Result.failed(f"Channel {channel} is already in use")

    def repeat_servo(self, channel, pwm, count, cycle_s) -> Result:
        self._note("repeat_servo", channel, pwm, count, cycle_s)
        return Result.accepted()

    def set_relay(self, relay, state) -> Result:
        self._note("set_relay", relay, state)
        return Result.accepted()

    def repeat_relay(self, relay, count, cycle_s) -> Result:
        self._note("repeat_relay", relay, count, cycle_s)
        return Result.accepted()

    def gripper(self, action) -> Result:
        self._note("gripper", action)
        return Result.accepted()

    def do_winch(self, instance, action, length, rate, component=False) -> Result:
        self._note("do_winch", instance, action, length, rate, component)
        return Result.failed("Winch: none (WINCH_TYPE 0: no winch fitted)")   # (no drum: winch None)

    def land_start(self) -> Result:
        self._note("land_start")
        return Result.failed("Mode change to AUTO RTL failed: No landing sequence found")

    def run_prearm_checks(self) -> Result:
        self._note("run_prearm_checks")
        if not self.armable:
            self.events.append(Event("statustext", "PreArm: not ready", 2))
        return Result.accepted()

    def calibrate(self, what) -> Result:
        self._note("calibrate", what)
        return Result.accepted() if not self.armed else Result.temporarily_rejected("Calibration: disarm first")

    def start_mag_cal(self, mask, retry, autosave, delay_s, autoreboot) -> Result:
        self._note("start_mag_cal", mask, retry, autosave, delay_s, autoreboot)
        return Result.accepted()

    def accept_mag_cal(self, mask) -> Result:
        self._note("accept_mag_cal", mask)
        return Result.accepted()

    def cancel_mag_cal(self, mask) -> Result:
        self._note("cancel_mag_cal", mask)
        return Result.accepted()

    def motor_test(self, motor, throttle, timeout_s, count) -> Result:
        self._note("motor_test", motor, throttle, timeout_s, count)
        return Result.accepted()

    def reset_parameters(self) -> Result:
        self._note("reset_parameters")
        return Result.accepted()

    def reboot(self) -> Result:
        self._note("reboot")
        return Result.failed("Reboot refused: the vehicle is armed") if self.armed else Result.accepted()
