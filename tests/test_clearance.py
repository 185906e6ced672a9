"""Clearance: coal's distances against brute force, and the distance Jacobian against FD."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from carote.control import (
    Box,
    Capsule,
    Cylinder,
    HalfSpace,
    LinkShape,
    Obstacle,
    Sphere,
    clearances,
    link_clearances,
    minimum_clearance,
    nearest_distance,
    primitive_distance,
)
from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.kinematics import KinematicState
from carote.robots import youbot


def _surface_samples(shape, pose: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Points on (or, for a half-space, a patch of) the primitive's boundary, in the world."""
    if isinstance(shape, Sphere):
        directions = rng.normal(size=(count, 3))
        local = shape.radius * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    elif isinstance(shape, Box):
        h = np.array(shape.half_extents)
        local = rng.uniform(-h, h, size=(count, 3))
        face = rng.integers(0, 3, size=count)
        local[np.arange(count), face] = h[face] * rng.choice([-1.0, 1.0], size=count)
    elif isinstance(shape, Capsule):
        directions = rng.normal(size=(count, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        axis = rng.uniform(-shape.half_length, shape.half_length, size=count)
        local = shape.radius * directions
        local[:, 2] += np.where(
            np.abs(directions[:, 2]) > 0.999, np.sign(directions[:, 2]) * shape.half_length, axis
        )
    else:
        raise AssertionError(shape)
    return local @ pose[:3, :3].T + pose[:3, 3]


def _random_pose(rng: np.random.Generator, spread: float) -> np.ndarray:
    return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * spread).homogeneous


SHAPES = [Sphere(0.2), Box((0.3, 0.1, 0.2)), Capsule(0.1, 0.25)]


@pytest.mark.parametrize("shape_a", SHAPES, ids=lambda s: type(s).__name__)
@pytest.mark.parametrize("shape_b", SHAPES, ids=lambda s: type(s).__name__)
def test_distance_against_brute_force(shape_a, shape_b) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(12)
    for _ in range(4):
        pose_a, pose_b = _random_pose(rng, 0.2), _random_pose(rng, 0.2)
        pose_b[:3, 3] += np.array([2.0, 0.0, 0.0])  # separated
        distance, p_a, p_b, normal = primitive_distance(shape_a, pose_a, shape_b, pose_b)
        samples_a = _surface_samples(shape_a, pose_a, rng, 1500)
        samples_b = _surface_samples(shape_b, pose_b, rng, 1500)
        # Brute force over sampled surface points: never below the true distance, close above it.
        pairwise = np.linalg.norm(samples_a[:, None, :] - samples_b[None, :, :], axis=2).min()
        assert distance <= pairwise + 1e-9
        assert pairwise - distance < 0.05
        assert np.linalg.norm(p_a - p_b) == pytest.approx(distance, abs=1e-8)
        np.testing.assert_allclose(normal, (p_a - p_b) / distance, atol=1e-6)


def test_half_space_and_penetration() -> None:
    floor = HalfSpace((0.0, 0.0, 1.0), 0.0)
    for height in (0.5, 0.05):
        distance, p_a, _, normal = primitive_distance(
            Sphere(0.1), np.r_[0.3, 0.2, height], floor, None
        )
        assert distance == pytest.approx(height - 0.1, abs=1e-9)
        np.testing.assert_allclose(normal, [0, 0, 1], atol=1e-9)
        np.testing.assert_allclose(p_a, [0.3, 0.2, height - 0.1], atol=1e-9)
    overlap, *_ = primitive_distance(
        Sphere(0.2), np.zeros(3), Box((0.1, 0.1, 0.1)), np.r_[0.25, 0, 0]
    )
    assert overlap == pytest.approx(-0.05, abs=1e-6)
    cylinder, *_ = primitive_distance(Sphere(0.1), np.r_[0, 0, 1.0], Cylinder(0.2, 0.3), None)
    assert cylinder == pytest.approx(0.6, abs=1e-6)


def test_distance_jacobian_matches_finite_differences() -> None:
    robot = youbot()
    links = [
        LinkShape("arm_link_3", Capsule(0.04, 0.06), np.r_[0.0, 0.0, 0.065]),
        LinkShape("ee", Sphere(0.05)),
        LinkShape("base_link", Box((0.285, 0.18, 0.05))),
    ]
    obstacles = [
        Obstacle(Box((0.1, 0.1, 0.3)), np.r_[0.9, 0.3, 0.3], "box"),
        Obstacle(Sphere(0.15), np.r_[0.2, -0.8, 0.5], "ball"),
        Obstacle(
            Capsule(0.05, 0.4),
            _random_pose(np.random.default_rng(1), 0.1) + np.diag([0, 0, 0, 0]),
            "pole",
        ),
    ]
    rng = np.random.default_rng(4)
    step = 1e-6
    for _ in range(10):
        q = robot.random_configuration(rng, base_box=((-0.2, 0.2), (-0.2, 0.2), (-0.5, 0.5)))
        u = rng.normal(size=robot.n_u)
        pairs = clearances(robot, q, links, obstacles)
        plus = clearances(robot, robot.integrate(q, u, step), links, obstacles)
        minus = clearances(robot, robot.integrate(q, u, -step), links, obstacles)
        for pair, p, m in zip(pairs, plus, minus, strict=True):
            if pair.distance < 1e-3:
                continue
            assert pair.jacobian @ u == pytest.approx(
                (p.distance - m.distance) / (2 * step), abs=1e-5
            )
    closest = minimum_clearance(robot, robot.home(), links, obstacles)
    assert closest.distance == min(
        c.distance for c in clearances(robot, robot.home(), links, obstacles)
    )


def test_bad_shapes() -> None:
    with pytest.raises(DegenerateGeometryError):
        Sphere(0.0)
    with pytest.raises(DegenerateGeometryError):
        Box((0.1, -0.1, 0.1))
    with pytest.raises(DegenerateGeometryError):
        HalfSpace((0.0, 0.0, 0.0))
    with pytest.raises(ConfigurationError, match="half-space"):
        LinkShape("ee", HalfSpace((0.0, 0.0, 1.0)))
    with pytest.raises(ConfigurationError, match="rigid transform"):
        Obstacle(Sphere(0.1), np.ones((4, 4)))
    with pytest.raises(ConfigurationError, match="at least one link"):
        minimum_clearance(youbot(), youbot().home(), [], [Obstacle(Sphere(0.1))])


ROBOT_LINKS = [
    LinkShape("ee", Sphere(0.05)),
    LinkShape("arm_link_4", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
    LinkShape("arm_link_3", Capsule(0.04, 0.06), np.array([0.0, 0.0, 0.065])),
    LinkShape("arm_link_2", Cylinder(0.05, 0.08)),
]


def _random_obstacles(rng: np.random.Generator) -> list[Obstacle]:
    obstacles = []
    for index in range(int(rng.integers(1, 7))):
        pose = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform([0.0, -0.8, 0.0], [1.2, 0.8, 0.8]))
        shape = [
            Sphere(float(rng.uniform(0.02, 0.2))),
            Box(tuple(rng.uniform(0.02, 0.3, size=3))),
            Capsule(float(rng.uniform(0.02, 0.1)), float(rng.uniform(0.02, 0.3))),
            Cylinder(float(rng.uniform(0.02, 0.2)), float(rng.uniform(0.02, 0.3))),
        ][index % 4]
        obstacles.append(Obstacle(shape, pose.homogeneous, f"o{index}"))
    if rng.random() < 0.3:
        obstacles.append(Obstacle(HalfSpace((0.0, 0.0, 1.0), -0.05), np.eye(4), "floor"))
    return obstacles


@pytest.mark.parametrize("within_m", [0.05, 0.15, 0.4])
def test_pruned_clearances_equal_the_full_computation(within_m: float) -> None:
    """The cut-off path returns exactly the near pairs and the closest pair, with equal values."""
    robot = youbot()
    rng = np.random.default_rng(31)
    pruned_some = False
    for _ in range(60):
        q = robot.random_configuration(rng)
        q[robot.n_a :] = rng.uniform([-0.3, -0.3, -np.pi], [0.3, 0.3, np.pi])
        obstacles = _random_obstacles(rng)
        full = clearances(robot, q, ROBOT_LINKS, obstacles)
        near = clearances(robot, q, ROBOT_LINKS, obstacles, within_m=within_m)
        closest = min(full, key=lambda c: c.distance)
        expected = [c for c in full if c.distance < within_m or c is closest]
        assert [(c.link, c.obstacle) for c in near] == [(c.link, c.obstacle) for c in expected]
        for got, want in zip(near, expected, strict=True):
            assert got.distance == pytest.approx(want.distance, abs=1e-12)
            np.testing.assert_allclose(got.jacobian, want.jacobian, atol=1e-12)
            np.testing.assert_allclose(got.point_link, want.point_link, atol=1e-12)
        pruned_some |= len(near) < len(full)
    assert pruned_some


def test_rounded_boxes_hold_their_shapes() -> None:
    """Every boundary sample of a primitive lies inside its rounded box (the bound's premise)."""
    rng = np.random.default_rng(5)
    for shape in [Sphere(0.2), Box((0.3, 0.1, 0.2)), Capsule(0.1, 0.25)]:
        half, radius = shape.rounded_box()
        local = _surface_samples(shape, np.eye(4), rng, 2000)
        outside = np.maximum(np.abs(local) - np.asarray(half), 0.0)
        assert (np.linalg.norm(outside, axis=1) <= radius + 1e-12).all()
        assert (np.linalg.norm(local, axis=1) <= shape.bounding_radius + 1e-12).all()
    cylinder = Cylinder(0.1, 0.3)
    half, radius = cylinder.rounded_box()
    angle = rng.uniform(0, 2 * np.pi, 500)
    rim = np.column_stack([0.1 * np.cos(angle), 0.1 * np.sin(angle), rng.uniform(-0.3, 0.3, 500)])
    assert (np.abs(rim) <= np.asarray(half) + 1e-12).all()
    assert radius == 0.0
    assert (np.linalg.norm(rim, axis=1) <= cylinder.bounding_radius + 1e-12).all()
    assert HalfSpace((0.0, 0.0, 1.0)).rounded_box() is None


def test_bad_cutoff() -> None:
    robot = youbot()
    with pytest.raises(ConfigurationError, match="within_m"):
        clearances(robot, robot.home(), ROBOT_LINKS, [Obstacle(Sphere(0.1))], within_m=0.0)


@pytest.mark.parametrize("within_m", [1e-9, 0.15])
def test_nearest_distance_is_the_minimum_of_the_pruned_pairs(within_m: float) -> None:
    """The distance alone (a run's log) is the minimum of link_clearances, bit for bit."""
    robot = youbot()
    rng = np.random.default_rng(47)
    for _ in range(60):
        q = robot.random_configuration(rng)
        q[robot.n_a :] = rng.uniform([-0.3, -0.3, -np.pi], [0.3, 0.3, np.pi])
        obstacles = _random_obstacles(rng)
        state = KinematicState(robot, q)
        nearest = nearest_distance(state, ROBOT_LINKS, obstacles, within_m)
        pairs = link_clearances(KinematicState(robot, q), ROBOT_LINKS, obstacles, within_m)
        assert nearest == min(c.distance for c in pairs)  # the same number, not just close
        full = clearances(robot, q, ROBOT_LINKS, obstacles)
        assert nearest == pytest.approx(min(c.distance for c in full), abs=1e-12)
    with pytest.raises(ConfigurationError, match="at least one link"):
        nearest_distance(KinematicState(robot, robot.home()), ROBOT_LINKS, [], 1e-9)
