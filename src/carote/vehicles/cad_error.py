"""A nominal vehicle model with a documented CAD error in the flippers, for the model ablation.

In simulation the nominal model is exact (the MJCF and the Pinocchio model come from one parameter
table), so an identified model can only tie with it. A real robot's CAD model is not exact: a
flipper's belt, bolts and cabling are missing or approximated. :func:`cad_error_model` gives what
such a user model looks like: each flipper *link* (the plate, not its pseudo-wheels)

- weighs :data:`FLIPPER_MASS_SCALE` times its true mass (+30 %), its rotational inertia about its
  centre of mass scaled alike;
- has its centre of mass :data:`FLIPPER_COM_SHIFT_M` (2 cm) further from the pivot along the
  flipper than the truth (0.10 m instead of 0.08 m for the default table).

The drive's armature and the wheels stay exact (a datasheet gives the rotor inertia). With the
default table a level flipper's gravity torque rises from 0.80 to 1.09 N m (its first moment
about the pivot, link and wheels together, from 0.082 to 0.111 kg m): an observer built on it
reads the difference as an external torque.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from carote.vehicles.body_tree import flipper_names
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model

__all__ = ["FLIPPER_COM_SHIFT_M", "FLIPPER_MASS_SCALE", "cad_error_model"]

#: Factor on each flipper link's mass and rotational inertia in the CAD-error model (-).
FLIPPER_MASS_SCALE = 1.3
#: Shift [m] of each flipper link's centre of mass away from its pivot in the CAD-error model.
FLIPPER_COM_SHIFT_M = 0.02


def cad_error_model(
    params: VehicleParameters = ABSOLEM,
    mass_scale: float = FLIPPER_MASS_SCALE,
    com_shift_m: float = FLIPPER_COM_SHIFT_M,
) -> pin.Model:
    """The vehicle's Pinocchio model with the flipper links' CAD error of the module docstring.

    Args:
        params: The (true) vehicle.
        mass_scale: Factor on each flipper link's mass and inertia about its centre of mass (-).
        com_shift_m: Shift [m] of each flipper link's centre of mass along the flipper, away
            from the pivot (negative: toward it).

    Returns:
        A model with the nominal one's joints, names and coordinates (an observer accepts it
        in place of the nominal one).
    """
    model = vehicle_pinocchio_model(params)
    for name in flipper_names():
        jid = model.getJointId(name)
        inertia = model.inertias[jid]
        com = np.array(inertia.lever)
        outward = np.sign(com[0]) if com[0] != 0.0 else 1.0
        com[0] += outward * com_shift_m
        model.inertias[jid] = pin.Inertia(
            mass_scale * inertia.mass, com, mass_scale * np.array(inertia.inertia)
        )
    return model
