"""Flight controllers behind one interface (cascade PID, PD-ADRC), the shared mixer/motor inverse,
the sensors step and in-flight switching. See docs/control.md."""
from autopilot.control.adrc import PDADRC
from autopilot.control.base import ControlOutput, Controller, Estimate, Setpoint
from autopilot.control.common import Frame
from autopilot.control.pid import CascadePID
from autopilot.control.sensors import SensorConfig, Sensors
from autopilot.control.switching import SwitchingController, make_controller

__all__ = ["PDADRC", "CascadePID", "ControlOutput", "Controller", "Estimate", "Setpoint", "Frame",
           "SensorConfig", "Sensors", "SwitchingController", "make_controller"]
