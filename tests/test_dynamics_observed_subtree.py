"""The observer's row evaluators: the same rows as the full terms (issue 11, observer speed)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from carote.dynamics import FloatingBaseDynamics, MobileManipulatorDynamics
from carote.dynamics.observed_subtree import ObservedSubtree
from carote.errors import ConfigurationError
from carote.robots import youbot
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model


def _vehicle_state(rng: np.random.Generator, model: pin.Model) -> tuple[np.ndarray, ...]:
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    return q, rng.normal(size=model.nv), rng.normal(scale=5.0, size=model.nv)


def test_the_subtree_drops_the_chassis_wheels_and_keeps_the_flipper_rows_bit_for_bit(
    rng: np.random.Generator,
) -> None:
    full = vehicle_pinocchio_model()
    dynamics = FloatingBaseDynamics(full, actuated=flipper_names())
    rows = list(dynamics.coordinate_index(flipper_names()))
    subtree = ObservedSubtree(full, rows)
    assert subtree.dropped > 0  # the chassis's track wheels
    assert subtree.model.nv == full.nv - subtree.dropped
    full_data, sub_data = full.createData(), subtree.model.createData()
    for _ in range(20):
        q, v, a = _vehicle_state(rng, full)
        tau = pin.rnea(full, full_data, q, v, a)
        sub_q, sub_v = subtree.reduce_state(q, v)
        sub_tau = pin.rnea(subtree.model, sub_data, sub_q, sub_v, a.take(subtree.v_index))
        np.testing.assert_array_equal(sub_tau.take(subtree.rows), tau.take(rows))


def test_row_inverse_dynamics_equals_the_rows_of_m_a_plus_bias(rng: np.random.Generator) -> None:
    full = vehicle_pinocchio_model()
    dynamics = FloatingBaseDynamics(full, actuated=flipper_names())
    rows = dynamics.coordinate_index(flipper_names())
    evaluate = dynamics.row_inverse_dynamics(rows)
    assert evaluate is not None
    terms = dynamics.row_terms(rows)
    for _ in range(20):
        q, v, a = _vehicle_state(rng, full)
        mass, bias = dynamics.mass_and_bias(q, v)
        expected = (mass @ a + bias + dynamics.friction(v))[list(rows)]
        np.testing.assert_allclose(evaluate(q, v, a), expected, rtol=1e-12, atol=1e-10)
        mass_rows, bias_rows = terms(q, v)
        np.testing.assert_array_equal(mass_rows, mass[list(rows)])
        np.testing.assert_array_equal(bias_rows, (bias + dynamics.friction(v))[list(rows)])


@pytest.mark.parametrize("momentum", [False, True])
def test_youbot_row_terms_are_the_rows_of_the_full_terms(
    rng: np.random.Generator, momentum: bool
) -> None:
    robot = youbot()
    dynamics = MobileManipulatorDynamics(robot)
    rows = dynamics.coordinate_index(robot.arm_joint_names[1:4])  # contiguous
    odd_rows = (rows[2], rows[0])  # out of order: a fancy index
    for chosen in (rows, odd_rows):
        terms = dynamics.row_terms(chosen, momentum=momentum)
        for _ in range(10):
            q = robot.home() + rng.normal(scale=0.3, size=robot.n)
            v = rng.normal(size=robot.n)
            full = (
                dynamics.mass_and_momentum_bias(q, v) if momentum else dynamics.mass_and_bias(q, v)
            )
            friction = dynamics.friction(v)[list(chosen)]
            bias = full[1][list(chosen)] + (-friction if momentum else friction)
            mass_rows, bias_rows = terms(q, v)
            np.testing.assert_array_equal(mass_rows, full[0][list(chosen)])
            np.testing.assert_array_equal(bias_rows, bias)
    assert dynamics.row_inverse_dynamics(rows) is None  # the youBot keeps the remembered terms


def test_empty_or_unknown_rows_are_refused() -> None:
    full = vehicle_pinocchio_model()
    with pytest.raises(ConfigurationError, match="rows is empty"):
        ObservedSubtree(full, [])
    with pytest.raises(ConfigurationError, match=f"0..{full.nv - 1}"):
        ObservedSubtree(full, [full.nv])
