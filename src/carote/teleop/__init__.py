"""Orbit-mode semi-autonomous teleoperation (thesis chapter 3)."""

from carote.teleop.commands import (
    CommandError,
    OrbitCommand,
    OrbitLimits,
    orbit_position,
    spherical_coordinates,
)
from carote.teleop.controller import ControlOutput, OrbitController, OrbitDiagnostics, OrbitParams

__all__ = [
    "CommandError",
    "ControlOutput",
    "OrbitCommand",
    "OrbitController",
    "OrbitDiagnostics",
    "OrbitLimits",
    "OrbitParams",
    "orbit_position",
    "spherical_coordinates",
]
