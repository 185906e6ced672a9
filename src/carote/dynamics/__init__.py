"""Dynamic model of mobile manipulators on Pinocchio (thesis section 2.2)."""

from carote.dynamics.friction import friction_torque
from carote.dynamics.inverse_dynamics_model import InverseDynamicsModel
from carote.dynamics.model import RigidBodyModel, RowInverseDynamics, RowTerms
from carote.dynamics.pinocchio_dynamics import FloatingBaseDynamics, MobileManipulatorDynamics
from carote.dynamics.reduced import ReducedDynamics, reduced_dynamics, reduced_forward_dynamics
from carote.dynamics.rigid_body import (
    forward_dynamics,
    gravity,
    inverse_dynamics,
    mass_matrix,
    nonlinear_effects,
)

__all__ = [
    "FloatingBaseDynamics",
    "InverseDynamicsModel",
    "MobileManipulatorDynamics",
    "ReducedDynamics",
    "RigidBodyModel",
    "RowInverseDynamics",
    "RowTerms",
    "forward_dynamics",
    "friction_torque",
    "gravity",
    "inverse_dynamics",
    "mass_matrix",
    "nonlinear_effects",
    "reduced_dynamics",
    "reduced_forward_dynamics",
]
