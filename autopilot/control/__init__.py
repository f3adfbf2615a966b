"""Flight controllers from one table (cascade PID, PD-ADRC: :mod:`autopilot.control.table`), their
shared numba pieces (position loop, force -> attitude, mixer, motor inverse and model), the sensors
step and in-flight switching. See docs/control.md.

Equation numbers in this package are the seed thesis'; "ERRATA n" / "ERRATA §k" is erratum n / section k
of docs/thesis.md, which gives the conventions and the corrected equations.
"""
from autopilot.control.adrc import PDADRC
from autopilot.control.base import ControllerBase, ControlOutput, Estimate, Setpoint
from autopilot.control.common import Frame
from autopilot.control.pid import CascadePID
from autopilot.control.sensors import SensorConfig, Sensors
from autopilot.control.switching import SwitchingController
from autopilot.control.table import make_controller

__all__ = ["PDADRC", "CascadePID", "ControlOutput", "ControllerBase", "Estimate", "Setpoint", "Frame",
           "SensorConfig", "Sensors", "SwitchingController", "make_controller"]
