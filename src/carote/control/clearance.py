"""Clearance between robot links and obstacles, with the distance's rate per command.

Robot links are modelled as primitives rigidly attached to frames (:class:`LinkShape`), obstacles
as primitives placed in the world (:class:`Obstacle`). Distances, witness points and normals come
from ``coal`` (the collision library Pinocchio builds on); the distance's Jacobian
``dd/du = n^T J_p`` (``n`` the unit normal from the obstacle to the link, ``J_p`` the Jacobian of
the link's witness point) lets a repulsive field act in joint space (thesis eq. 3.5).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import numpy.typing as npt

from carote import _validation as check
from carote._validation import FloatArray
from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.kinematics import pose_and_jacobian, skew
from carote.robots.mobile_manipulator import MobileManipulator

__all__ = [
    "Box",
    "Capsule",
    "Clearance",
    "Cylinder",
    "HalfSpace",
    "LinkShape",
    "Obstacle",
    "Shape",
    "Sphere",
    "clearances",
    "minimum_clearance",
    "primitive_distance",
]


def _positive(name: str, value: float) -> float:
    number = check.scalar(name, value)
    if number <= 0.0:
        raise DegenerateGeometryError(f"{name} must be positive, got {number}")
    return number


@dataclass(frozen=True)
class Sphere:
    """Sphere of ``radius`` [m] centred at the local origin."""

    radius: float

    def __post_init__(self) -> None:
        _positive("radius", self.radius)

    def to_coal(self) -> coal.CollisionGeometry:
        return coal.Sphere(self.radius)


@dataclass(frozen=True)
class Box:
    """Box with ``half_extents`` (x, y, z) [m], centred at the local origin."""

    half_extents: tuple[float, float, float]

    def __post_init__(self) -> None:
        if len(self.half_extents) != 3:
            raise DegenerateGeometryError("a box needs three half-extents (x, y, z)")
        for value in self.half_extents:
            _positive("half_extents", value)

    def to_coal(self) -> coal.CollisionGeometry:
        x, y, z = self.half_extents
        return coal.Box(2.0 * x, 2.0 * y, 2.0 * z)


@dataclass(frozen=True)
class Capsule:
    """Capsule: segment of ``half_length`` [m] on the local z axis, swept by ``radius`` [m]."""

    radius: float
    half_length: float

    def __post_init__(self) -> None:
        _positive("radius", self.radius)
        _positive("half_length", self.half_length)

    def to_coal(self) -> coal.CollisionGeometry:
        return coal.Capsule(self.radius, 2.0 * self.half_length)


@dataclass(frozen=True)
class Cylinder:
    """Cylinder of ``radius`` [m] and ``half_height`` [m] along the local z axis."""

    radius: float
    half_height: float

    def __post_init__(self) -> None:
        _positive("radius", self.radius)
        _positive("half_height", self.half_height)

    def to_coal(self) -> coal.CollisionGeometry:
        return coal.Cylinder(self.radius, 2.0 * self.half_height)


@dataclass(frozen=True)
class HalfSpace:
    """The solid ``{x : normal . x <= offset}`` in local coordinates (e.g. a floor or a wall)."""

    normal: tuple[float, float, float]
    offset: float = 0.0

    def __post_init__(self) -> None:
        vector = check.vector("normal", self.normal, 3)
        if np.linalg.norm(vector) < 1e-12:
            raise DegenerateGeometryError("a half-space needs a non-zero normal")
        check.scalar("offset", self.offset)

    def to_coal(self) -> coal.CollisionGeometry:
        vector = np.asarray(self.normal, dtype=np.float64)
        norm = float(np.linalg.norm(vector))
        return coal.Halfspace(vector / norm, self.offset / norm)


Shape = Sphere | Box | Capsule | Cylinder | HalfSpace


def _pose(name: str, pose: npt.ArrayLike | None) -> FloatArray:
    if pose is None:
        return np.eye(4)
    array = np.asarray(pose, dtype=np.float64)
    if array.shape == (3,):
        transform = np.eye(4)
        transform[:3, 3] = check.vector(name, array, 3)
        return transform
    return check.homogeneous(name, array)


@dataclass(frozen=True)
class Obstacle:
    """A primitive placed in the world.

    Attributes:
        shape: The primitive.
        pose: ``world_T_obstacle``, 4x4 (or a translation (3,)) [m].
        name: Label used in results.
        geometry: The primitive as a ``coal`` geometry (derived).
    """

    shape: Shape
    pose: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = "obstacle"
    geometry: coal.CollisionGeometry = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _pose("pose", self.pose))
        object.__setattr__(self, "geometry", self.shape.to_coal())


@dataclass(frozen=True)
class LinkShape:
    """A primitive rigidly attached to a robot frame.

    Attributes:
        frame: Frame the primitive moves with.
        shape: The primitive (a half-space is not allowed on a robot).
        placement: ``frame_T_shape``, 4x4 (or a translation (3,)) [m].
        name: Label used in results; defaults to the frame name.
        geometry: The primitive as a ``coal`` geometry (derived).
    """

    frame: str
    shape: Shape
    placement: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = ""
    geometry: coal.CollisionGeometry = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.shape, HalfSpace):
            raise ConfigurationError("a robot link cannot be a half-space")
        object.__setattr__(self, "placement", _pose("placement", self.placement))
        object.__setattr__(self, "name", self.name or self.frame)
        object.__setattr__(self, "geometry", self.shape.to_coal())


@dataclass(frozen=True)
class Clearance:
    """Distance between one link and one obstacle.

    Attributes:
        link, obstacle: Names of the pair.
        distance: Signed distance [m]; negative when the shapes overlap (penetration depth).
        point_link, point_obstacle: World witness points [m].
        normal: Unit vector from the obstacle towards the link (direction of increasing distance).
        jacobian: ``dd/du`` ``(n_u,)``: rate of the distance per unit command.
    """

    link: str
    obstacle: str
    distance: float
    point_link: FloatArray
    point_obstacle: FloatArray
    normal: FloatArray
    jacobian: FloatArray


def _transform(pose: FloatArray) -> coal.Transform3s:
    return coal.Transform3s(pose[:3, :3].copy(), pose[:3, 3].copy())


def _coal_distance(
    geometry_a: coal.CollisionGeometry,
    transform_a: coal.Transform3s,
    geometry_b: coal.CollisionGeometry,
    transform_b: coal.Transform3s,
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance, witness points and the unit normal from ``b`` towards ``a``."""
    result = coal.DistanceResult()
    distance = float(
        coal.distance(geometry_a, transform_a, geometry_b, transform_b, _REQUEST, result)
    )
    p_a = np.array(result.getNearestPoint1())
    p_b = np.array(result.getNearestPoint2())
    normal = -np.array(result.normal)  # coal's normal points from a to b
    norm = float(np.linalg.norm(normal))
    if norm < 1e-12:
        raise DegenerateGeometryError("the shapes touch at a point where no normal is defined")
    return distance, p_a, p_b, normal / norm


_REQUEST = coal.DistanceRequest()


def primitive_distance(
    shape_a: Shape, pose_a: npt.ArrayLike, shape_b: Shape, pose_b: npt.ArrayLike
) -> tuple[float, FloatArray, FloatArray, FloatArray]:
    """Signed distance between two placed primitives.

    Returns:
        ``(distance [m], point_a, point_b, normal)``: witness points in the world and the unit
        normal pointing from ``b`` towards ``a``.
    """
    return _coal_distance(
        shape_a.to_coal(),
        _transform(_pose("pose_a", pose_a)),
        shape_b.to_coal(),
        _transform(_pose("pose_b", pose_b)),
    )


def clearances(
    model: MobileManipulator,
    q: npt.ArrayLike,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
) -> tuple[Clearance, ...]:
    """Distance, witness points, normal and distance Jacobian for every link-obstacle pair.

    One kinematics pass per link: the witness point's Jacobian is formed from the link frame's
    Jacobian as ``J_v - [R o]_x J_w``.
    """
    q = model.check_configuration(q)
    obstacle_transforms = [_transform(obstacle.pose) for obstacle in obstacles]
    results = []
    for link in links:
        frame_world, J = pose_and_jacobian(model, q, link.frame)  # (4, 4), (6, n_u)
        shape_world = _transform(frame_world @ link.placement)
        for obstacle, transform in zip(obstacles, obstacle_transforms, strict=True):
            distance, p_link, p_obstacle, normal = _coal_distance(
                link.geometry, shape_world, obstacle.geometry, transform
            )
            lever = p_link - frame_world[:3, 3]  # the witness point relative to the frame origin
            J_point = J[:3] - skew(lever) @ J[3:]  # (3, n_u)
            results.append(
                Clearance(
                    link.name, obstacle.name, distance, p_link, p_obstacle, normal, normal @ J_point
                )
            )
    return tuple(results)


def minimum_clearance(
    model: MobileManipulator,
    q: npt.ArrayLike,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
) -> Clearance:
    """The link-obstacle pair with the smallest signed distance."""
    if not links or not obstacles:
        raise ConfigurationError("minimum_clearance needs at least one link and one obstacle")
    return min(clearances(model, q, links, obstacles), key=lambda c: c.distance)
