"""Compile the vehicle's numba kernels ahead of an episode's first step.

An episode's step runs three compiled loops: the flipper contact truth
(:class:`~carote.vehicles.contact_truth.FlipperContactWriter`), the step's control
(:meth:`~carote.vehicles.simulation.VehicleSimulation.step`) and the MuJoCo-to-Pinocchio state
(:func:`~carote.vehicles.pinocchio_model.mujoco_to_pinocchio_state`). numba compiles each on its
first call (seconds) and caches the machine code on disk; :func:`compile_vehicle_kernels`, which
``python -m carote.compile_kernels`` calls, moves that cost out of the first episode.
"""

from __future__ import annotations

from carote.terrain.course import load_course
from carote.vehicles.commands import TrackSpeeds, VehicleCommand
from carote.vehicles.contact_truth import compile_contact_kernel
from carote.vehicles.pinocchio_model import mujoco_to_pinocchio_state
from carote.vehicles.simulation import VehicleSimulation, build_vehicle_scene

__all__ = ["compile_vehicle_kernels"]


def compile_vehicle_kernels() -> bool:
    """Compile (or load from numba's cache) the vehicle's kernels: one step on the flat course.

    Returns:
        Whether the contact loop reproduces numpy's sums on this machine (False: episodes take
        the numpy path for the contact truth; see
        :func:`~carote.vehicles.contact_truth.contact_kernel_is_exact`).
    """
    exact = compile_contact_kernel()
    simulation = VehicleSimulation(build_vehicle_scene(load_course("flat")))
    simulation.step(VehicleCommand(TrackSpeeds(0.1, 0.1), (0.0, 0.0, 0.0, 0.0)))
    mujoco_to_pinocchio_state(simulation.data.qpos, simulation.data.qvel)
    return exact
