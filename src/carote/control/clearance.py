"""Clearance between robot links and obstacles, with the distance's rate per command.

Robot links are modelled as primitives rigidly attached to frames (:class:`LinkShape`), obstacles
as primitives placed in the world (:class:`Obstacle`). Distances, witness points and normals come
from ``coal`` (the collision library Pinocchio builds on); the distance's Jacobian
``dd/du = n^T J_p`` (``n`` the unit normal from the obstacle to the link, ``J_p`` the Jacobian of
the link's witness point) lets a repulsive field act in joint space (thesis eq. 3.5).
"""

from __future__ import annotations

import math
import operator
from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from carote import validation as check
from carote.control._clearance_kernel import lower_bounds_kernel
from carote.errors import ConfigurationError, DegenerateGeometryError
from carote.kinematics import KinematicState
from carote.robots.mobile_manipulator import MobileManipulator
from carote.validation import FloatArray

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
    "link_clearances",
    "minimum_clearance",
    "nearest_distance",
    "primitive_distance",
]


def _positive(name: str, value: float) -> float:
    number = check.scalar(name, value)
    if number <= 0.0:
        raise DegenerateGeometryError(f"{name} must be positive, got {number}")
    return number


class Shape(ABC):
    """A collision primitive in its local frame: what the clearance computation needs of it.

    Subclasses are frozen dataclasses that check their dimensions on construction.
    """

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the local origin that holds the shape (``inf``: none)."""

    @abstractmethod
    def rounded_box(self) -> tuple[tuple[float, float, float], float] | None:
        """``(half_extents [m], radius [m])`` of a rounded box about the origin holding the shape.

        ``None`` when no box holds it (a half-space).
        """

    @abstractmethod
    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry."""


@dataclass(frozen=True)
class Sphere(Shape):
    """Sphere of ``radius`` [m] centred at the local origin."""

    radius: float

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        _positive("radius", self.radius)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the local origin that holds the shape."""
        return float(self.radius)

    def rounded_box(self) -> tuple[tuple[float, float, float], float]:
        """``(half_extents, radius)`` of a rounded box holding the shape (here: the sphere)."""
        return (0.0, 0.0, 0.0), float(self.radius)

    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry."""
        return coal.Sphere(self.radius)


@dataclass(frozen=True)
class Box(Shape):
    """Box with ``half_extents`` (x, y, z) [m], centred at the local origin."""

    half_extents: tuple[float, float, float]

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        if len(self.half_extents) != 3:
            raise DegenerateGeometryError("a box needs three half-extents (x, y, z)")
        for value in self.half_extents:
            _positive("half_extents", value)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the local origin that holds the shape."""
        return float(np.linalg.norm(self.half_extents))

    def rounded_box(self) -> tuple[tuple[float, float, float], float]:
        """``(half_extents, radius)`` of a rounded box holding the shape (here: the box)."""
        x, y, z = self.half_extents
        return (float(x), float(y), float(z)), 0.0

    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry."""
        x, y, z = self.half_extents
        return coal.Box(2.0 * x, 2.0 * y, 2.0 * z)


@dataclass(frozen=True)
class Capsule(Shape):
    """Capsule: segment of ``half_length`` [m] on the local z axis, swept by ``radius`` [m]."""

    radius: float
    half_length: float

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        _positive("radius", self.radius)
        _positive("half_length", self.half_length)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the local origin that holds the shape."""
        return float(self.radius + self.half_length)

    def rounded_box(self) -> tuple[tuple[float, float, float], float]:
        """``(half_extents, radius)`` of a rounded box holding the shape (here: the capsule)."""
        return (0.0, 0.0, float(self.half_length)), float(self.radius)

    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry."""
        return coal.Capsule(self.radius, 2.0 * self.half_length)


@dataclass(frozen=True)
class Cylinder(Shape):
    """Cylinder of ``radius`` [m] and ``half_height`` [m] along the local z axis."""

    radius: float
    half_height: float

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        _positive("radius", self.radius)
        _positive("half_height", self.half_height)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest sphere about the local origin that holds the shape."""
        return float(math.hypot(self.radius, self.half_height))

    def rounded_box(self) -> tuple[tuple[float, float, float], float]:
        """``(half_extents, radius)`` of a rounded box holding the shape (its bounding box)."""
        r = float(self.radius)
        return (r, r, float(self.half_height)), 0.0

    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry."""
        return coal.Cylinder(self.radius, 2.0 * self.half_height)


@dataclass(frozen=True)
class HalfSpace(Shape):
    """The solid ``{x : normal . x <= offset}`` in local coordinates (e.g. a floor or a wall)."""

    normal: tuple[float, float, float]
    offset: float = 0.0

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        vector = check.vector("normal", self.normal, 3)
        if np.linalg.norm(vector) < 1e-12:
            raise DegenerateGeometryError("a half-space needs a non-zero normal")
        check.scalar("offset", self.offset)

    @property
    def bounding_radius(self) -> float:
        """Unbounded: a half-space is never culled by a bounding-sphere test."""
        return math.inf

    def rounded_box(self) -> None:
        """None: no box holds a half-space."""
        return None

    def to_coal(self) -> coal.CollisionGeometry:
        """The primitive as a ``coal`` geometry (normal scaled to unit length)."""
        vector = np.asarray(self.normal, dtype=np.float64)
        norm = float(np.linalg.norm(vector))
        return coal.Halfspace(vector / norm, self.offset / norm)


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
        transform: ``pose`` as a ``coal`` transform (derived).
    """

    shape: Shape
    pose: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = "obstacle"
    geometry: coal.CollisionGeometry = field(init=False, repr=False, compare=False)
    transform: coal.Transform3s = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        object.__setattr__(self, "pose", _pose("pose", self.pose))
        object.__setattr__(self, "geometry", self.shape.to_coal())
        object.__setattr__(self, "transform", _transform(self.pose))


@dataclass(frozen=True)
class LinkShape:
    """A primitive rigidly attached to a robot frame.

    Attributes:
        frame: Frame the primitive moves with.
        shape: The primitive (a half-space is not allowed on a robot).
        placement: ``frame_T_shape``, 4x4 (or a translation (3,)) [m].
        name: Label used in results; defaults to the frame name.
        geometry: The primitive as a ``coal`` geometry (derived).
        placement_se3: ``placement`` as a Pinocchio ``SE3`` (derived).
    """

    frame: str
    shape: Shape
    placement: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = ""
    geometry: coal.CollisionGeometry = field(init=False, repr=False, compare=False)
    placement_se3: pin.SE3 = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Check the dimensions (positive, finite) and build the derived fields."""
        if isinstance(self.shape, HalfSpace):
            raise ConfigurationError("a robot link cannot be a half-space")
        object.__setattr__(self, "placement", _pose("placement", self.placement))
        object.__setattr__(self, "name", self.name or self.frame)
        object.__setattr__(self, "geometry", self.shape.to_coal())
        object.__setattr__(self, "placement_se3", pin.SE3(self.placement))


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
    # The getters return fresh arrays (copies of the result's vectors).
    p_a: FloatArray = result.getNearestPoint1()
    p_b: FloatArray = result.getNearestPoint2()
    x, y, z = result.normal.tolist()  # coal's normal points from a to b
    norm = math.sqrt(x * x + y * y + z * z)
    if norm < 1e-12:
        raise DegenerateGeometryError("the shapes touch at a point where no normal is defined")
    normal = np.array([-x / norm, -y / norm, -z / norm])
    return distance, p_a, p_b, normal


_REQUEST = coal.DistanceRequest()


def _coal_distance_only(
    geometry_a: coal.CollisionGeometry,
    transform_a: coal.Transform3s,
    geometry_b: coal.CollisionGeometry,
    transform_b: coal.Transform3s,
) -> float:
    """The signed distance of :func:`_coal_distance` (the same query), without the witnesses.

    The degenerate normal raises as there, so both give a number in the same cases.
    """
    result = coal.DistanceResult()
    distance = float(
        coal.distance(geometry_a, transform_a, geometry_b, transform_b, _REQUEST, result)
    )
    x, y, z = result.normal.tolist()
    if math.sqrt(x * x + y * y + z * z) < 1e-12:
        raise DegenerateGeometryError("the shapes touch at a point where no normal is defined")
    return distance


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
    within_m: float | None = None,
) -> tuple[Clearance, ...]:
    """Distance, witness points, normal and distance Jacobian for link-obstacle pairs.

    Without ``within_m`` every pair is computed, in the order (link, obstacle). With it, only
    the pairs closer than ``within_m`` [m] and the closest pair overall are returned (in the
    same order): see :func:`link_clearances`.

    Raises:
        InvalidInputError: ``within_m`` not a positive finite number.
    """
    state = KinematicState(model, q)
    if within_m is None:
        return _all_clearances(state, links, obstacles)
    cutoff = check.scalar("within_m", within_m, minimum=0.0, strict=True)
    return link_clearances(state, links, obstacles, cutoff)


def link_clearances(
    state: KinematicState,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
    within_m: float,
) -> tuple[Clearance, ...]:
    """The link-obstacle pairs closer than ``within_m`` [m], and the closest pair, at a state.

    The distance from the centre of a sphere bounding the link to a rounded box holding the
    obstacle, less that sphere's radius, is a lower bound on the pair's distance; the exact
    distance (``coal``) is computed only where that bound is below ``within_m`` or below the
    best exact distance found so far, so the returned minimum is exact and far pairs cost
    almost nothing. This is what a repulsive field with influence distance ``d0 = within_m``
    needs (eq. 3.5).

    The witness point's Jacobian is ``J_v - [R o]_x J_w`` from the link frame's Jacobian, which
    the state computes once per frame. The answer is kept on the state, so every task of a
    control period that asks with the same links, obstacles and ``within_m`` shares it.

    Args:
        state: The robot's kinematic state.
        links: Primitives on the robot.
        obstacles: Primitives in the world.
        within_m: Cutoff distance [m], ``> 0`` (checked by the caller).

    Returns:
        The kept pairs in (link, obstacle) order; empty without links or obstacles.
    """
    if not links or not obstacles:
        return ()
    # The ids identify the caller's objects, which outlive the state's period.
    key = ("link_clearances", tuple(map(id, links)), tuple(map(id, obstacles)), within_m)
    return state.memo(key, lambda: _near_clearances(state, links, obstacles, within_m))


def _near_clearances(
    state: KinematicState,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
    cutoff: float,
) -> tuple[Clearance, ...]:
    exact: dict[tuple[int, int], tuple[float, FloatArray, FloatArray, FloatArray]] = {}
    walk = _PairWalk(state, links, obstacles, cutoff)
    for i, j, transform in walk:
        result = _coal_distance(
            links[i].geometry, transform, obstacles[j].geometry, obstacles[j].transform
        )
        exact[i, j] = result
        walk.best = min(walk.best, result[0])
    best = walk.best
    kept = sorted(key for key, value in exact.items() if value[0] < cutoff or value[0] == best)
    results = []
    for i, j in kept:
        distance, p_link, p_obstacle, normal = exact[i, j]
        frame = links[i].frame
        results.append(
            _clearance(
                links[i],
                obstacles[j],
                state.frame_position(frame),
                state.jacobian(frame),
                distance,
                p_link,
                p_obstacle,
                normal,
            )
        )
    return tuple(results)


def nearest_distance(
    state: KinematicState,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
    within_m: float,
) -> float:
    """The smallest link-obstacle distance [m] at a state: the minimum of :func:`link_clearances`.

    The same pairs as :func:`link_clearances` with the same ``within_m`` are computed, by the
    same ``coal`` query, so the number is the same bit for bit; only the distance is kept (no
    witness points, no Jacobian), for a caller that needs the number alone (a run's log). A
    tiny ``within_m`` computes little more than the closest pair.

    Args:
        state: The robot's kinematic state.
        links: Primitives on the robot (at least one).
        obstacles: Primitives in the world (at least one).
        within_m: Cutoff distance [m], ``> 0`` (checked by the caller).

    Raises:
        ConfigurationError: no link or no obstacle.
    """
    if not links or not obstacles:
        raise ConfigurationError("nearest_distance needs at least one link and one obstacle")
    walk = _PairWalk(state, links, obstacles, within_m)
    for i, j, transform in walk:
        distance = _coal_distance_only(
            links[i].geometry, transform, obstacles[j].geometry, obstacles[j].transform
        )
        walk.best = min(walk.best, distance)
    return walk.best


class _PairWalk:
    """The pairs ``(i, j)`` whose exact distance is needed, nearest lower bound first.

    Iterating yields each pair with its link's ``coal`` transform; the caller lowers
    :attr:`best` to the best exact distance found so far. The walk stops at the first bound at
    or beyond both ``cutoff`` and :attr:`best`: sorted, no later pair can be in range or beat it.
    """

    __slots__ = ("best", "cutoff", "links", "obstacles", "state")

    def __init__(
        self,
        state: KinematicState,
        links: Sequence[LinkShape],
        obstacles: Sequence[Obstacle],
        cutoff: float,
    ) -> None:
        """Keep the pairs' inputs; nothing is computed before the walk starts."""
        self.state, self.links, self.obstacles, self.cutoff = state, links, obstacles, cutoff
        self.best = math.inf

    def __iter__(self) -> Iterator[tuple[int, int, coal.Transform3s]]:
        """The pairs to compute, each with its link's ``coal`` transform."""
        state, links, cutoff = self.state, self.links, self.cutoff
        k = len(self.obstacles)
        lower_bounds, order = _lower_bounds_of(state, links, self.obstacles)
        bounds = lower_bounds.tolist()
        link_transforms: dict[int, coal.Transform3s] = {}
        for flat in order:
            bound = bounds[flat]
            if bound >= cutoff and bound >= self.best:
                return
            i, j = divmod(flat, k)
            transform = link_transforms.get(i)
            if transform is None:  # Pinocchio's product: the exact distances' inputs
                placed = state.frame_placement(links[i].frame) * links[i].placement_se3
                transform = coal.Transform3s(placed.rotation, placed.translation)
                link_transforms[i] = transform
            yield i, j, transform


def _lower_bounds_of(
    state: KinematicState, links: Sequence[LinkShape], obstacles: Sequence[Obstacle]
) -> tuple[FloatArray, list[int]]:
    """Lower bounds [m] on every pair's distance, at ``i k + j``, and the pairs sorted by them."""
    stack = _stacked(links, obstacles)
    m, k = len(links), len(obstacles)
    frame_poses = np.empty((m, 4, 4))
    for i, link in enumerate(links):
        frame_poses[i] = state.frame_pose(link.frame)
    lower_bounds = np.empty(m * k)
    order = lower_bounds_kernel()(
        frame_poses,
        stack.placements,
        stack.link_radii,
        stack.rotations,
        stack.translations,
        stack.half_extents,
        stack.radii,
        stack.unbounded,
        np.empty((m, 3, 4)),  # world_T_shape of each link (its centre for the bounds)
        lower_bounds,
    ).tolist()
    return lower_bounds, order


@dataclass(frozen=True)
class _PairStack:
    """Links and obstacles as arrays for the compiled lower bound (:mod:`._clearance_kernel`).

    Links are bounding spheres about their primitive's origin; obstacles are rounded boxes
    (``R_j``, ``t_j``, half-extents ``h_j``, radius ``r_j``), half-spaces flagged.
    """

    links: tuple[LinkShape, ...]
    obstacles: tuple[Obstacle, ...]
    placements: FloatArray  # (m, 4, 4): frame_T_shape
    link_radii: FloatArray  # (m,)
    rotations: FloatArray  # (k, 3, 3): R_j
    translations: FloatArray  # (k, 3): t_j
    half_extents: FloatArray  # (k, 3)
    radii: FloatArray  # (k,)
    unbounded: npt.NDArray[np.bool_]  # (k,) half-spaces: always computed exactly


_STACK_CACHE: list[_PairStack] = []


def _same(a: Sequence[object], b: Sequence[object]) -> bool:
    return a is b or (len(a) == len(b) and all(map(operator.is_, a, b)))


def _stacked(links: Sequence[LinkShape], obstacles: Sequence[Obstacle]) -> _PairStack:
    """The stack for these links and obstacles, reused while the caller passes the same objects."""
    if _STACK_CACHE:
        cached = _STACK_CACHE[0]
        if _same(cached.links, links) and _same(cached.obstacles, obstacles):
            return cached
    boxes = [obstacle.shape.rounded_box() for obstacle in obstacles]
    stack = _PairStack(
        links=tuple(links),
        obstacles=tuple(obstacles),
        placements=np.array([link.placement for link in links]),
        link_radii=np.array([link.shape.bounding_radius for link in links]),
        rotations=np.array([obstacle.pose[:3, :3] for obstacle in obstacles]),
        translations=np.array([obstacle.pose[:3, 3] for obstacle in obstacles]),
        half_extents=np.array([(0.0, 0.0, 0.0) if b is None else b[0] for b in boxes]),
        radii=np.array([0.0 if b is None else b[1] for b in boxes]),
        unbounded=np.array([b is None for b in boxes]),
    )
    _STACK_CACHE[:] = [stack]
    return stack


def _clearance(
    link: LinkShape,
    obstacle: Obstacle,
    frame_origin: FloatArray,
    J: FloatArray,
    distance: float,
    p_link: FloatArray,
    p_obstacle: FloatArray,
    normal: FloatArray,
) -> Clearance:
    # n^T (J_v - [l]_x J_w) = n^T J_v - (n x l)^T J_w, with l the witness point relative to
    # the frame origin (the point's Jacobian, J_p, projected on the normal).
    nx, ny, nz = normal.tolist()
    lx, ly, lz = (p_link - frame_origin).tolist()
    weights = np.array([nx, ny, nz, ly * nz - lz * ny, lz * nx - lx * nz, lx * ny - ly * nx])
    return Clearance(link.name, obstacle.name, distance, p_link, p_obstacle, normal, weights @ J)


def _all_clearances(
    state: KinematicState,
    links: Sequence[LinkShape],
    obstacles: Sequence[Obstacle],
) -> tuple[Clearance, ...]:
    obstacle_transforms = [obstacle.transform for obstacle in obstacles]
    results = []
    for link in links:
        frame_world, J = (
            state.frame_pose(link.frame),
            state.jacobian(link.frame),
        )  # (4, 4), (6, n_u)
        shape_world = _transform(frame_world @ link.placement)
        for obstacle, transform in zip(obstacles, obstacle_transforms, strict=True):
            distance, p_link, p_obstacle, normal = _coal_distance(
                link.geometry, shape_world, obstacle.geometry, transform
            )
            results.append(
                _clearance(
                    link, obstacle, frame_world[:3, 3], J, distance, p_link, p_obstacle, normal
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
