"""Orbit-mode semi-autonomous teleoperation (thesis chapter 3)."""

from carote.teleop.commands import (
    CommandError,
    OrbitCommand,
    OrbitLimits,
    orbit_position,
    spherical_coordinates,
)
from carote.teleop.controller import OrbitController
from carote.teleop.diagnostics import ControlOutput, OrbitDiagnostics
from carote.teleop.params import OrbitParams
from carote.teleop.params_file import load_orbit_params, orbit_params_from_mapping
from carote.teleop.safety import limit_command
from carote.teleop.servo_guard import ServoGuard
from carote.teleop.tangent import OrbitTwist, integrate_orbit_velocity, project_twist_to_orbit

__all__ = [
    "CommandError",
    "ControlOutput",
    "OrbitCommand",
    "OrbitController",
    "OrbitDiagnostics",
    "OrbitLimits",
    "OrbitParams",
    "OrbitTwist",
    "ServoGuard",
    "integrate_orbit_velocity",
    "limit_command",
    "load_orbit_params",
    "orbit_params_from_mapping",
    "orbit_position",
    "project_twist_to_orbit",
    "spherical_coordinates",
]
