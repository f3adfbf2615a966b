"""The canister's gripper (ArduPilot's ``AP_Gripper``, servo type): DO_GRIPPER as a command and a mission
item. Release opens the hook: after the servo's actuation time the load is off
(:meth:`physics.Plant.release_load`: the cable carries nothing any more, the canister falls or floats on
its own, the quad's thrust trim drops by its weight). Grab closes the hook; it cannot pick a canister back
up (nothing re-attaches a load that has gone). Messages as ArduPilot's: "Gripper load releasing" /
"Gripper load released", "Gripper load grabbing" / "Gripper load grabbed". GRIP_ENABLE 0: refused, as
ArduPilot refuses a disabled gripper. Simulation time; the navigation tick steps it while it moves.
"""
from __future__ import annotations

from mission.status import Label, Result

ACTUATION_S = 0.5        # s, ArduPilot's SERVO_ACTUATION_TIME: the hook's travel (AP_Gripper_Servo)
RELEASE, GRAB = 0, 1     # DO_GRIPPER param2 (GRIPPER_ACTIONS)


class GripperState(Label):
    GRABBED = "grabbed"
    RELEASING = "releasing"
    RELEASED = "released"
    GRABBING = "grabbing"


class Gripper:
    """``release_load()`` detaches the plant's load; ``say(text)`` tells the GCS."""

    def __init__(self, release_load, say):
        self._release_load = release_load
        self._say = say
        self.state = GripperState.GRABBED     # the canister hangs on the hook at start
        self._t = 0.0

    @property
    def moving(self) -> bool:
        return self.state in (GripperState.RELEASING, GripperState.GRABBING)

    def command(self, action: float, enabled: bool, t: float) -> Result:
        """DO_GRIPPER param2 ``action`` (0 release, 1 grab) at sim time ``t``."""
        if not enabled:
            return Result.failed("Gripper: not enabled (GRIP_ENABLE 0)")
        if action == RELEASE:
            if self.state in (GripperState.GRABBED, GripperState.GRABBING):
                self.state, self._t = GripperState.RELEASING, t
                self._say("Gripper load releasing")
            return Result.accepted()
        if action == GRAB:
            if self.state in (GripperState.RELEASED, GripperState.RELEASING):
                self.state, self._t = GripperState.GRABBING, t
                self._say("Gripper load grabbing")
            return Result.accepted()
        return Result.failed(f"Gripper: action {action:g} must be 0 (release) or 1 (grab)")

    def step(self, t: float) -> None:
        """The hook reaches its end after :data:`ACTUATION_S`: released, the load is off."""
        if not self.moving or t - self._t < ACTUATION_S:
            return
        if self.state == GripperState.RELEASING:
            self.state = GripperState.RELEASED
            self._release_load()
            self._say("Gripper load released")
        else:
            self.state = GripperState.GRABBED
            self._say("Gripper load grabbed")
