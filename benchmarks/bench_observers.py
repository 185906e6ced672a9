"""Momentum observer: one ``update`` on the youBot (issue 10 target: <= 15 us median) and on the
vehicle's four flipper rows (issue 11), the one-RNEA step against the generic path (the rows of
the whole CRBA and RNEA of the 42-coordinate model), at a random state.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bench_vehicle import generic_flipper_observer
from carote.dynamics import MobileManipulatorDynamics
from carote.observers import MomentumObserver, SmoothCoulombModel
from carote.robots import youbot
from carote.vehicles import flipper_observer
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model
from harness import Case

robot = youbot()
rng = np.random.default_rng(0)
q = robot.home()
dq = rng.normal(scale=0.3, size=robot.n)
tau = rng.normal(size=robot.n_a)
exact = MomentumObserver(robot, 50.0, 0.001)
exact.reset(q, dq)
euler = MomentumObserver(robot, 50.0, 0.001, method="forward_euler")
euler.reset(q, dq)
smooth_model = SmoothCoulombModel(MobileManipulatorDynamics(robot), robot.joint_friction)
smooth = MomentumObserver(robot, 50.0, 0.001, model=smooth_model)
smooth.reset(q, dq)

vehicle = vehicle_pinocchio_model()
vehicle_q = pin.randomConfiguration(vehicle, -np.ones(vehicle.nq), np.ones(vehicle.nq))
vehicle_v = rng.normal(scale=0.3, size=vehicle.nv)
vehicle_tau = rng.normal(size=4)
flippers = flipper_observer()
flippers.reset(vehicle_q, vehicle_v)
flippers_generic = generic_flipper_observer()
flippers_generic.reset(vehicle_q, vehicle_v)
FLIPPERS = "vehicle flipper observer update, floating base, one RNEA on the observed subtree"

CASES = [
    Case(
        "youbot MomentumObserver.update, discrete-exact (CRBA + RNEA)",
        lambda: exact.update(q, dq, tau),
        target_us=15.0,
    ),
    Case(
        "youbot MomentumObserver.update, forward Euler (CRBA + C + g)",
        lambda: euler.update(q, dq, tau),
        peer="youbot MomentumObserver.update, discrete-exact (CRBA + RNEA)",
    ),
    Case(
        "youbot MomentumObserver.update, discrete-exact, smooth Coulomb (experiment default)",
        lambda: smooth.update(q, dq, tau),
        target_us=15.0,
        peer="youbot MomentumObserver.update, discrete-exact (CRBA + RNEA)",
    ),
    Case(FLIPPERS, lambda: flippers.update(vehicle_q, vehicle_v, vehicle_tau)),
    Case(
        "vehicle flipper observer update, floating base, generic rows (CRBA + RNEA, 42 dof)",
        lambda: flippers_generic.update(vehicle_q, vehicle_v, vehicle_tau),
        peer=FLIPPERS,
    ),
]
