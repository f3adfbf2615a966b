"""A small fake of what a flight mode may touch (``autopilot.modes.base.ModeContext``): it records
what the mode asked for, so that a mode's test needs no plant, controller or flight."""
from __future__ import annotations

from types import SimpleNamespace

from autopilot.flight import Flight, Phase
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
        self.calls.append(("set_goal", tuple(goal)))

    def reset(self, pos):
        self.pos = list(pos)
        self.calls.append(("reset", tuple(pos)))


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
                 position_ok=True):
        self.armed = armed
        self.landed = landed
        self.time_s = 10.0
        self.home = (0.0, 0.0, 0.0)
        self.params = {}
        self.flight = Flight(phase, 0.0, yaw=0.5)
        self.shaper = FakeShaper()
        self.executor = executor
        self.mission_count = mission_count
        self.position_ok = position_ok
        self.speed_override = None
        self.heading = None
        self.estimate = SimpleNamespace(pos=(3.0, 4.0, 4.8), euler=(0.0, 0.0, 0.5))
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

    def begin_attitude(self, roll, pitch, yaw, yaw_rate, climb):
        self.calls.append(("begin_attitude", roll, pitch, yaw, yaw_rate, climb))
        self.flight = Flight(Phase.FLY, self.time_s, yaw=yaw, target="attitude", attitude=(roll, pitch))
