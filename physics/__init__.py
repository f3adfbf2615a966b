"""The slung-load quadrotor plant (pure dynamics; knows nothing of controllers or MAVLink): docs/physics.md.

Equation numbers in this package are the seed thesis'; "ERRATA n" / "ERRATA §k" is erratum n / section k
of docs/thesis.md, which gives the conventions and the corrected equations.
"""
from physics.environment import Environment, FluidLaw, Noise, WaterBody, box_water
from physics.params import PlantParams
from physics.schema import ConfigError
from physics.plant import Outputs, Plant, PlantEvents, rotation_matrix
from physics.state import State

__all__ = ["Environment", "FluidLaw", "Noise", "WaterBody", "box_water", "ConfigError",
           "PlantParams", "Outputs", "Plant", "PlantEvents", "rotation_matrix", "State"]
