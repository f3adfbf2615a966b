"""What a flight mode is, and what it may touch of the vehicle.

A mode is one class (one module of this package, one row of :data:`autopilot.modes.REGISTRY`), as an
ArduCopter mode is one ``mode_*.cpp``: its number and name, what it allows (arming, GCS targets, a GCS
take-off), what it needs (a position estimate), and four hooks the vehicle calls:

* :meth:`FlightMode.enter` — may the vehicle switch to this mode now? A refusal names its reason
  (``Result``); it changes nothing;
* :meth:`FlightMode.start` — the mode begins flying (armed only; after the previous mode's ``exit``);
* :meth:`FlightMode.exit` — the mode is left (armed only);
* :meth:`FlightMode.step` — once per navigation tick while armed, after the shared navigation phases
  (take-off, land, RTL: :mod:`autopilot.flight`) have stepped.

A mode touches the vehicle only through :class:`ModeContext` (the vehicle implements it; the unit tests
use a small fake). Modes keep per-vehicle state on ``self`` (one instance per vehicle).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Protocol

from autopilot.flight import Phase
from mission.status import Result, Severity

if TYPE_CHECKING:                     # (types only: the modes never import the vehicle)
    from autopilot.flight import Flight
    from autopilot.navigator import TargetShaper
    from mission.executor import MissionExecutor
    from mission.nav import NavState


class ModeContext(Protocol):
    """What a mode may read and do (``autopilot.vehicle.Vehicle`` implements it)."""

    armed: bool
    home: tuple[float, float, float]          # m, ENU
    params: object                            # the ParamStore (read with .si)
    flight: "Flight"                          # the present navigation phase (read and replaced)
    shaper: "TargetShaper"                    # the navigation target
    executor: "MissionExecutor | None"        # the mission's sequencer (None: no mission)
    speed_override: float | None              # m/s, DO_CHANGE_SPEED / the mission's speed
    heading: object                           # what points the nose (autopilot.heading), None: held

    @property
    def landed(self) -> bool: ...

    @property
    def time_s(self) -> float: ...

    @property
    def estimate(self): ...                   # the controller's estimate (pos, vel, euler: ENU, rad)

    @property
    def mission_count(self) -> int: ...       # items of the stored mission, home included

    @property
    def position_ok(self) -> bool: ...        # the estimate has a usable position

    @property
    def flying(self) -> bool: ...             # armed and not idle on the ground

    @property
    def flight_mode(self) -> "FlightMode": ...   # the present mode

    def say(self, text: str, severity: int = Severity.INFO) -> None: ...

    def hold_here(self, phase: Phase = Phase.HOLD) -> None: ...

    def begin_takeoff(self, alt: float) -> None: ...      # m above home

    def begin_land(self, xy=None) -> None: ...            # over xy (default: the target's)

    def begin_rtl(self) -> None: ...

    def disarm_now(self, why: str) -> None: ...

    def change_mode(self, mode) -> Result: ...            # a mode switch from inside the flight

    def nav_state(self) -> "NavState": ...                # the mission executor's view now

    def do_action(self, action) -> Result: ...            # a mission DO item's effect (mission.nav.DoAction)
    def shore_clearance(self, pos) -> float: ...          # m from the frame at pos to the ground/banks


class FlightMode:
    """One flight mode. Class attributes describe it (ArduCopter's ``Mode`` virtuals); the hooks'
    defaults do nothing."""

    number: ClassVar[int]                     # ArduCopter's custom_mode number
    name: ClassVar[str]                       # ArduCopter's name (HEARTBEAT, STATUSTEXT, docs)
    allows_arming: ClassVar[bool] = False     # the vehicle may arm in this mode
    requires_position: ClassVar[bool] = True  # it needs a position estimate (ArduCopter requires_GPS)
    accepts_guided_targets: ClassVar[bool] = False   # SET_POSITION_TARGET_* are flown (GUIDED)
    user_takeoff: ClassVar[bool] = False      # a GCS NAV_TAKEOFF is flown in this mode
    level_attitude: ClassVar[bool] = False    # flown level with the altitude held, no position hold
    auto_yaw: ClassVar[bool] = False          # the nose follows CONDITION_YAW and a region of interest
    is_autopilot: ClassVar[bool] = False      # the autopilot flies it, not a pilot (ArduCopter is_autopilot:
    #                                           FS_OPTIONS "continue in pilot-controlled modes")
    stepping: ClassVar[bool] = False          # step() has work at every tick (no watched periods)
    summary: ClassVar[str] = ""               # one line for docs/vehicle.md

    def enter(self, v: ModeContext) -> Result:
        """May the vehicle switch to this mode now? (Changes nothing.) A mode that overrides it calls
        this first: a mode that needs a position is refused without one, as ArduCopter refuses it."""
        if self.requires_position and not v.position_ok:
            return self.refusal("requires position")
        return Result.accepted()

    def start(self, v: ModeContext, previous: "FlightMode") -> None:
        """Begin flying this mode (armed; ``previous`` has exited)."""

    def exit(self, v: ModeContext, following: "FlightMode") -> None:
        """This mode is left for ``following`` (armed)."""

    def step(self, v: ModeContext) -> None:
        """One navigation tick while armed, after the navigation phases stepped."""

    def watchable(self, v: ModeContext) -> bool:
        """False while :meth:`step` has work at every tick (the navigation watch may not skip it)."""
        return not self.stepping

    def refusal(self, why: str) -> Result:
        """ArduCopter's refusal text: "Mode change to NAME failed: why"."""
        return Result.failed(f"Mode change to {self.name} failed: {why}")


class HoldingMode(FlightMode):
    """A mode that holds the present target when entered in flight (GUIDED, LOITER, ALT_HOLD, BRAKE);
    on the ground before take-off it does nothing."""

    def start(self, v: ModeContext, previous: FlightMode) -> None:
        if not v.landed or v.flight.phase != Phase.IDLE:
            v.hold_here()


class Unavailable(FlightMode):
    """An ArduCopter mode this vehicle does not fly: every switch to it is refused with ``why``."""

    why: ClassVar[str] = "not available on this vehicle"

    def enter(self, v: ModeContext) -> Result:
        return Result.denied(f"Mode change to {self.name} ({self.number}) failed: {self.why}")


def unavailable(number: int, name: str, why: str, *, allows_arming: bool = False,
                requires_position: bool = True) -> type[Unavailable]:
    """The class of an ArduCopter mode that is refused with ``why`` (a row of the registry)."""
    return type(name.title().replace("_", ""), (Unavailable,),
                {"number": number, "name": name, "why": why, "allows_arming": allows_arming,
                 "requires_position": requires_position, "summary": f"refused: {why}",
                 "__doc__": f"{name} ({number}): refused, {why}."})
