r"""The momentum observer on the vehicle's four flipper joints (thesis eqs. 4.1-4.4).

:func:`flipper_observer` builds a :class:`~carote.observers.MomentumObserver` on the vehicle's
floating-base Pinocchio model (:func:`~carote.vehicles.pinocchio_model.vehicle_pinocchio_model`)
that observes the flipper rows only. It plugs into :func:`~carote.vehicles.episode.run_episode`
as ``residual=...``.

Two readings of the same observer:

- ``"floating_base"`` (default): the flipper rows of the whole system's momentum balance,

  .. math:: S \dot p = S (\tau + C^T v - g + \tau_{ext}), \qquad p = M(q) v,

  fed the measured base twist (IMU and odometry) and no base acceleration. With the default
  ``"discrete_exact"`` discretization and the simulator's own velocities the residual equals the
  true external flipper torque low-passed by ``K / (s + K)`` (eq. 4.3).
- ``"fixed_base"``: the thesis's reading (eq. 4.4), the base twist taken as zero in the observer
  (the base orientation still sets the direction of gravity); the base's motion then leaks into
  the residual. Kept as an ablation.

The model is the nominal one unless another :class:`~carote.dynamics.RigidBodyModel` of the
same vehicle (same name and coordinates) is passed: an identified one
(:meth:`carote.vehicles.identified_vehicle_model.IdentifiedVehicleModel.dynamics`, from
``carote contact identify``) or the CAD-error one of the model ablation
(:func:`carote.vehicles.cad_error.cad_error_model`).
"""

from __future__ import annotations

from typing import Literal

from carote.dynamics import FloatingBaseDynamics, RigidBodyModel
from carote.errors import ConfigurationError
from carote.observers import MomentumObserver
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.mjcf import PHYSICS_DT_S
from carote.vehicles.parameters import ABSOLEM, VehicleParameters
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model

__all__ = [
    "DEFAULT_FLIPPER_OBSERVER_GAIN",
    "OBSERVER_READINGS",
    "flipper_observer",
    "nominal_vehicle_dynamics",
]

ObserverReading = Literal["floating_base", "fixed_base"]
#: The two readings of the observer (see the module docstring).
OBSERVER_READINGS: tuple[str, ...] = ("floating_base", "fixed_base")
#: Observer gain K [1/s]: a 20 ms time constant, twenty physics steps (the facts used 50 1/s at
#: 1 kHz on an arm); the residual's lag behind the true torque is about 1/K.
DEFAULT_FLIPPER_OBSERVER_GAIN = 50.0


def nominal_vehicle_dynamics(params: VehicleParameters = ABSOLEM) -> FloatingBaseDynamics:
    """The nominal floating-base dynamics of the vehicle with the four flippers as actuated joints.

    Args:
        params: The vehicle.
    """
    return FloatingBaseDynamics(vehicle_pinocchio_model(params), actuated=flipper_names())


def flipper_observer(
    gain_per_s: float = DEFAULT_FLIPPER_OBSERVER_GAIN,
    reading: ObserverReading = "floating_base",
    model: RigidBodyModel | None = None,
    params: VehicleParameters = ABSOLEM,
    dt_s: float = PHYSICS_DT_S,
) -> MomentumObserver:
    """A momentum observer of the four flipper joints, ready for ``run_episode(residual=...)``.

    Args:
        gain_per_s: Observer gain K [1/s] (> 0).
        reading: ``"floating_base"`` or ``"fixed_base"`` (the thesis's eq. 4.4, an ablation).
        model: An identified model of the vehicle; None for the nominal one.
        params: The vehicle (for the nominal model).
        dt_s: Sample time [s] of the observer (the physics step of the episodes).

    Raises:
        ConfigurationError: An unknown ``reading``, or a gain or step that is not positive.
        ModelError: ``model`` describes another robot.
    """
    if reading not in OBSERVER_READINGS:
        raise ConfigurationError(
            f"unknown observer reading {reading!r}; choose one of {', '.join(OBSERVER_READINGS)}"
        )
    return MomentumObserver(
        nominal_vehicle_dynamics(params),
        gain_per_s,
        dt_s,
        joints=flipper_names(),
        model=model,
        moving_base=reading == "floating_base",
    )
