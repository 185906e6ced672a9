"""Dynamic model of mobile manipulators on Pinocchio (thesis section 2.2)."""

from carote.dynamics.rigid_body import (
    forward_dynamics,
    gravity,
    inverse_dynamics,
    mass_matrix,
    nonlinear_effects,
)

__all__ = ["forward_dynamics", "gravity", "inverse_dynamics", "mass_matrix", "nonlinear_effects"]
