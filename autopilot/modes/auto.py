"""AUTO (3): fly the stored mission. The mode is the adapter between the vehicle and the mission
executor (:mod:`mission.executor`, pure): each navigation tick it hands the executor the vehicle's
:class:`mission.nav.NavState` and flies the :class:`mission.nav.NavCommand` it gets back (the kinds'
contract is in :mod:`mission.nav`).

As ArduCopter's ``mode_auto.cpp``: entering needs a mission ("Mode change to AUTO failed: no mission
loaded"); armed on the ground the mission must begin with a NAV_TAKEOFF ("Auto: Missing Takeoff Cmd");
entering resumes a paused mission, else starts it; leaving pauses it. Not armable."""
from __future__ import annotations

from autopilot.flight import RTL_PHASES, Flight, Phase
from autopilot.modes.base import FlightMode
from autopilot.modes.rtl import Rtl
from mission.executor import MissionExecutor, MissionState
from mission.nav import NavCommand, NavKind
from mission.status import Result, Severity

AUTO_NO_TAKEOFF = "Auto: Missing Takeoff Cmd"   # ArduCopter's refusal of AUTO on the ground (mode_auto.cpp)


def can_start(v, first: int | None = None) -> bool:
    """ArduCopter's rule for entering AUTO: armed on the ground, the mission must start with a
    NAV_TAKEOFF (else it would disarm there); disarmed or flying, any mission may start."""
    ex = v.executor
    if not (v.armed and v.landed) or ex is None:
        return True
    if ex.state == MissionState.PAUSED and first is None:
        return ex.starts_with_takeoff(ex.current_seq)
    return ex.starts_with_takeoff(first)


def running(v) -> bool:
    """The mission is being flown: armed, in AUTO, the executor active (ArduPilot's MISSION_RUNNING
    while armed)."""
    ex = v.executor
    return v.armed and v.mode == Auto.name and ex is not None and ex.state == MissionState.ACTIVE


def replace_problem(v, items) -> Result:
    """Why ``items`` may not replace the stored mission now: ArduCopter refuses to clear a mission it
    is flying (``AP_Mission::clear``: MAV_MISSION_ERROR for MISSION_CLEAR_ALL); an upload of home
    alone (count 0 or 1) would be the same clear. Any other mission replaces it in flight
    (:meth:`mission.executor.MissionExecutor.replace`)."""
    if len(items) <= 1 and running(v):
        return Result.failed(f"Mission clear refused: the mission is running (item {v.executor.current_seq}); "
                             f"leave AUTO first")
    return Result.accepted()


def executor_for(v, items) -> MissionExecutor | None:
    """The executor of a new stored mission: a mission running or paused goes on with the new items
    from its current index; otherwise a new one (not started)."""
    ex = v.executor
    if len(items) <= 1:
        return None
    if ex is not None and ex.state in (MissionState.ACTIVE, MissionState.PAUSED):
        ex.replace(items)
        return ex
    return MissionExecutor(items, v.params, v.origin)


class Auto(FlightMode):
    number = 3
    name = "AUTO"
    auto_yaw = True
    is_autopilot = True
    summary = "flies the stored mission (its SAMPLE items dip the canister)"

    def enter(self, v) -> Result:
        r = super().enter(v)
        if not r.ok:
            return r
        if v.mission_count <= 1:
            return self.refusal("no mission loaded")
        if not can_start(v):
            return Result.failed(AUTO_NO_TAKEOFF)
        return Result.accepted()

    def start(self, v, previous) -> None:
        ex = v.executor
        if ex is None:
            return
        if ex.state == MissionState.PAUSED:
            ex.resume()
        else:
            ex.start(None)   # on the ground, the mission's take-off item lifts off

    def exit(self, v, following) -> None:
        ex = v.executor
        if ex is not None and ex.state == MissionState.ACTIVE:
            ex.pause()

    def watchable(self, v) -> bool:
        ex = v.executor
        return ex is None or ex.state != MissionState.ACTIVE

    def step(self, v) -> None:
        ex = v.executor
        if ex is None or ex.state != MissionState.ACTIVE:
            return
        fly(v, ex.tick(v.nav_state()))
        for action in ex.drain_actions():     # the DO items' actions (yaw, ROI, servos, relays, gripper)
            v.do_action(action)


def fly(v, cmd: NavCommand) -> None:
    """Fly what the executor asks (see :mod:`mission.nav` for the kinds)."""
    k = cmd.kind
    if k == NavKind.IDLE:
        return
    if cmd.speed_xy is not None and cmd.speed_xy != v.speed_override:   # (every tick: set on a change)
        v.speed_override = cmd.speed_xy
    f = v.flight
    if k == NavKind.TAKEOFF:
        if v.landed and f.phase in (Phase.IDLE, Phase.LAND):
            v.begin_takeoff(cmd.pos_enu[2] - v.home[2])
            v.shaper.set_goal(cmd.pos_enu)
        elif f.phase != Phase.TAKEOFF:
            v.shaper.set_goal(cmd.pos_enu)
            v.flight = Flight(Phase.FLY, v.time_s, yaw=cmd.yaw if cmd.yaw is not None else f.yaw)
        return
    if k in (NavKind.POSITION, NavKind.HOLD):
        if v.landed and f.phase in (Phase.IDLE, Phase.LAND):
            return
        v.shaper.set_goal(cmd.pos_enu)
        yaw = cmd.yaw if cmd.yaw is not None else f.yaw
        if f.phase != Phase.FLY:
            v.flight = Flight(Phase.FLY, v.time_s, yaw=yaw)
        else:
            f.yaw = yaw
        return
    if k == NavKind.LAND:
        if f.phase != Phase.LAND:
            v.begin_land(cmd.pos_enu[:2] if cmd.pos_enu is not None else None)
        return
    if k == NavKind.RETURN:
        if f.phase not in RTL_PHASES + (Phase.LAND,):
            v.begin_rtl()           # the same RTL as RTL mode, flown in AUTO
        return
    if k == NavKind.RTL:
        v.say(f"Mission: RTL ({cmd.reason})" if cmd.reason else "Mission: RTL", Severity.WARNING)
        v.change_mode(Rtl.name)
        return
    if k == NavKind.DISARM:
        if v.landed:
            v.disarm_now("mission complete")
