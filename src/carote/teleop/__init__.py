"""Orbit-mode semi-autonomous teleoperation (thesis chapter 3)."""

from carote.teleop.commands import (
    CommandError,
    OrbitCommand,
    OrbitLimits,
    orbit_position,
    spherical_coordinates,
)
from carote.teleop.controller import ControlOutput, OrbitController, OrbitDiagnostics, OrbitParams
from carote.teleop.params_file import load_orbit_params, orbit_params_from_mapping

__all__ = [
    "CommandError",
    "ControlOutput",
    "OrbitCommand",
    "OrbitController",
    "OrbitDiagnostics",
    "OrbitLimits",
    "OrbitParams",
    "load_orbit_params",
    "orbit_params_from_mapping",
    "orbit_position",
    "spherical_coordinates",
]
