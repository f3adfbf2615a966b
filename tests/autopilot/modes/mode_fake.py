"""A small fake of what a flight mode may touch (``autopilot.modes.base.ModeContext``): it records
what the mode asked for, so that a mode's test needs no plant, controller or flight."""
from __future__ import annotations

from types import SimpleNamespace

from autopilot.flight import Flight, Phase
from autopilot.params import ParamStore
from autopilot.pilot import Demand
from mission.executor import MissionState
from mission.nav import NavState
from mission.status import Result


class FakeShaper:
    """The navigation target: position, velocity and goal, and what was asked of it."""

    def __init__(self, pos=(1.0, 2.0, 5.0)):
        self.pos = list(pos)
        self.vel = [0.4, -0.2, 0.0]
        self.goal = tuple(pos)
        self.calls: list[tuple] = []

    def set_goal(self, goal):
        self.goal = tuple(goal)
        self.vel_goal = None
        self.calls.append(("set_goal", tuple(goal)))

    def set_velocity(self, vel):
        self.vel_goal = tuple(vel)
        self.calls.append(("set_velocity", tuple(vel)))

    def reset(self, pos, vel=None):
        self.pos = list(pos)
        if vel is None:
            self.calls.append(("reset", tuple(pos)))
        else:
            self.vel = list(vel)
            self.calls.append(("reset", tuple(pos), tuple(vel)))

    def at_goal(self, tol=0.05):
        return max(abs(a - b) for a, b in zip(self.pos, self.goal)) < tol and max(map(abs, self.vel)) < 0.05


def sticks(roll=0.0, pitch=0.0, climb=0.0, yaw_rate=0.0, throttle=0.35, forward=0.0, right=0.0,
           throttle_zero=False):
    """A pilot's :class:`autopilot.pilot.Demand` (lean from ``roll``/``pitch`` rad)."""
    return Demand((roll, pitch), climb, yaw_rate, throttle, forward, right, throttle_zero)


class FakePath:
    """SMART_RTL's path (autopilot.srtl.SmartRtlPath's surface)."""

    def __init__(self, points=(), why=""):
        self.points = list(points)
        self.why = why
        self.given_back = None

    @property
    def active(self):
        return not self.why

    def take(self):
        route, self.points = list(reversed(self.points)), []
        return route

    def give_back(self, route):
        self.given_back = list(route)


class FakeExecutor:
    """The mission executor's surface the AUTO mode uses; ``commands`` are what tick() returns."""

    def __init__(self, state=MissionState.NOT_STARTED, takeoff_first=True, commands=()):
        self.state = state
        self.current_seq = 1
        self.takeoff_first = takeoff_first
        self.commands = list(commands)
        self.calls: list[tuple] = []

    def starts_with_takeoff(self, first=None):
        self.calls.append(("starts_with_takeoff", first))
        return self.takeoff_first

    def start(self, first=None):
        self.calls.append(("start", first))
        self.state = MissionState.ACTIVE
        return Result.accepted()

    def resume(self):
        self.calls.append(("resume",))
        self.state = MissionState.ACTIVE
        return Result.accepted()

    def pause(self):
        self.calls.append(("pause",))
        self.state = MissionState.PAUSED
        return Result.accepted()

    def tick(self, s: NavState):
        self.calls.append(("tick", s.time_s))
        return self.commands.pop(0)

    def drain_actions(self):
        out, self.actions = getattr(self, "actions", []), []
        return out

    def landing_start(self, pos):
        self.calls.append(("landing_start", tuple(pos)))
        return getattr(self, "land_start_seq", None)


class FakeVehicle:
    """A ModeContext: armed, in flight at 5 m over (1, 2), 10 s into the flight."""

    def __init__(self, *, armed=True, landed=False, phase=Phase.HOLD, executor=None, mission_count=0,
                 position_ok=True, pilot=None, path=None):
        self.armed = armed
        self.landed = landed
        self.time_s = 10.0
        self.home = (0.0, 0.0, 0.0)
        self.params = ParamStore()
        self.pilot = pilot
        self.smart_rtl = path if path is not None else FakePath()
        self.nav_dt = 0.02
        self.hover_thrust = 10.0
        self.flight = Flight(phase, 0.0, yaw=0.5)
        self.shaper = FakeShaper()
        self.executor = executor
        self.mission_count = mission_count
        self.position_ok = position_ok
        self.speed_override = None
        self.heading = None
        self.estimate = SimpleNamespace(pos=(3.0, 4.0, 4.8), vel=(0.5, -0.3, 0.0), euler=(0.0, 0.0, 0.5))
        self.calls: list[tuple] = []
        self.texts: list[str] = []

    def say(self, text, severity=6):
        self.texts.append(text)

    def shore_clearance(self, pos):
        return float("inf")          # (no shore anywhere near)

    def hold_here(self, phase=Phase.HOLD):
        self.calls.append(("hold_here",))
        self.flight = Flight(phase, self.time_s, yaw=self.flight.yaw)

    def begin_takeoff(self, alt):
        self.calls.append(("begin_takeoff", alt))
        self.flight = Flight(Phase.TAKEOFF, self.time_s)

    def begin_land(self, xy=None):
        self.calls.append(("begin_land", None if xy is None else tuple(xy)))
        self.flight = Flight(Phase.LAND, self.time_s)

    def begin_rtl(self):
        self.calls.append(("begin_rtl",))
        self.flight = Flight(Phase.RTL_CLIMB, self.time_s)

    def disarm_now(self, why):
        self.calls.append(("disarm_now", why))
        self.armed = False

    def change_mode(self, mode):
        self.calls.append(("change_mode", str(mode)))
        return Result.accepted()

    def nav_state(self):
        return NavState(time_s=self.time_s, pos_enu=tuple(self.estimate.pos), landed=self.landed)

    def do_action(self, action):
        self.calls.append(("do_action", action.kind, action.value))
        return Result.accepted()

    def fly_pilot(self, **sticks):
        self.calls.append(("fly_pilot", sticks))
        f = self.flight
        if f.target != "pilot":
            f = self.flight = Flight(Phase.FLY, self.time_s, target="pilot")
        f.attitude = sticks.get("lean")
        f.thrust = sticks.get("thrust")
        f.speeds = sticks.get("speeds")

    def idle_on_ground(self):
        self.calls.append(("idle_on_ground",))
        self.flight = Flight(Phase.IDLE, self.time_s)

    def begin_attitude(self, roll, pitch, yaw, yaw_rate, climb):
        self.calls.append(("begin_attitude", roll, pitch, yaw, yaw_rate, climb))
        self.flight = Flight(Phase.FLY, self.time_s, yaw=yaw, target="attitude", attitude=(roll, pitch))
