"""A course as a height grid, and that grid as a MuJoCo heightfield plus boxes for vertical faces.

The course runs along +x from x = 0, centred on y = 0, with flat aprons of :data:`APRON_M` before and
after it. Heights are sampled at the nodes of a regular grid (``cell_m`` apart). A heightfield joins
neighbouring nodes by triangles, so a riser becomes a slope one cell wide; each riser (of a step or
a stair) therefore gets a box that fills the slope's cell up to the upper level, and whose face is
vertical at the riser's position (the slope cell always lies on the riser's upper side).

Randomness (rubble blocks, roughness noise) is seeded per segment, ``default_rng([seed, index])``,
so a segment's terrain does not change when another segment is edited.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote.errors import ConfigurationError
from carote.terrain.course import Course
from carote.terrain.schema import (
    BumpsSegment,
    RampSegment,
    RubbleSegment,
    Segment,
    StairsSegment,
    StepSegment,
)

__all__ = ["APRON_M", "RiserBox", "TerrainGrid", "add_terrain_to_spec", "build_terrain_grid"]

FloatArray = npt.NDArray[np.float64]

#: Flat ground [m] before the course's start and after its end.
APRON_M = 1.0
#: Thickness [m] of the heightfield's base below its lowest point.
BASE_THICKNESS_M = 0.1


@dataclass(frozen=True)
class RiserBox:
    """A box that makes a riser's face vertical.

    Attributes:
        x_face_m: Position [m] of the vertical face.
        x_min_m: Start [m] of the box along x.
        x_max_m: End [m] of the box along x.
        top_m: Height [m] of the box's top (the upper level).
    """

    x_face_m: float
    x_min_m: float
    x_max_m: float
    top_m: float


@dataclass(frozen=True)
class TerrainGrid:
    """Heights of a course on a regular grid.

    Attributes:
        course: The course.
        seed: Seed of its random parts.
        x_m: Node positions along the course [m], shape (ncol,).
        y_m: Node positions across the course [m], shape (nrow,).
        heights_m: Heights [m], shape (nrow, ncol) (row = y index, as MuJoCo stores heightfields).
        risers: The boxes of the vertical faces.
    """

    course: Course
    seed: int
    x_m: FloatArray
    y_m: FloatArray
    heights_m: FloatArray
    risers: tuple[RiserBox, ...]

    @property
    def cell_m(self) -> float:
        """Node spacing [m]."""
        return float(self.x_m[1] - self.x_m[0])

    def height_at(self, x_m: float, y_m: float) -> float:
        """Height [m] of the surface at (x, y): the boxes over the bilinear interpolation of the grid.

        MuJoCo joins the nodes by two triangles per cell; bilinear interpolation agrees with it at
        the nodes and along the cell edges, and differs inside a cell by at most the roughness.
        """
        cell = self.cell_m
        # builtin min/max: np.clip on scalars costs microseconds, and this runs every step
        i = min(max((y_m - float(self.y_m[0])) / cell, 0.0), self.y_m.size - 1 - 1e-9)
        j = min(max((x_m - float(self.x_m[0])) / cell, 0.0), self.x_m.size - 1 - 1e-9)
        i0, j0 = int(i), int(j)
        a, b = i - i0, j - j0
        h = self.heights_m
        value = (1 - a) * ((1 - b) * h[i0, j0] + b * h[i0, j0 + 1]) + a * (
            (1 - b) * h[i0 + 1, j0] + b * h[i0 + 1, j0 + 1]
        )
        for box in self.risers:
            if box.x_min_m <= x_m <= box.x_max_m:
                value = max(value, box.top_m)
        return float(value)


def _profile(
    segment: Segment,
    u: FloatArray,
    start_level: float,
    rng: np.random.Generator,
    across: FloatArray,
) -> FloatArray:
    """Heights (ny, nu) [m] of a segment at ``u`` along and ``across`` it [m], from ``start_level``."""
    base = np.full(u.size, start_level)
    if isinstance(segment, RampSegment):
        base = start_level + u * math.tan(math.radians(segment.slope_deg))
    elif isinstance(segment, StepSegment):
        base = np.full(u.size, start_level + segment.height_m)
    elif isinstance(segment, StairsSegment):
        tread = segment.length_m / segment.count
        steps = np.minimum(np.floor(u / tread + 1e-9) + 1, segment.count)
        base = start_level + steps * segment.height_m
    elif isinstance(segment, BumpsSegment):
        base = start_level + segment.height_m * 0.5 * (
            1.0 - np.cos(2.0 * math.pi * segment.count * u / segment.length_m)
        )
    heights = np.tile(base, (across.size, 1))
    if isinstance(segment, RubbleSegment):
        heights += _rubble(segment, u, rng, across)
    if segment.roughness_m > 0.0:
        heights += rng.uniform(-segment.roughness_m, segment.roughness_m, heights.shape)
    return heights


def _rubble(
    segment: RubbleSegment, u: FloatArray, rng: np.random.Generator, across: FloatArray
) -> FloatArray:
    """Blocks 0.1-0.3 m on a side with heights uniform in [0, height_m], on a random grid."""

    def edges(length: float) -> FloatArray:
        cuts = [0.0]
        while cuts[-1] < length:
            cuts.append(cuts[-1] + float(rng.uniform(0.1, 0.3)))
        return np.asarray(cuts)

    x_edges = edges(segment.length_m)
    y_edges = edges(float(across[-1]))
    block_heights = rng.uniform(0.0, segment.height_m, (y_edges.size, x_edges.size))
    col = np.clip(np.searchsorted(x_edges, u, side="right") - 1, 0, x_edges.size - 1)
    row = np.clip(np.searchsorted(y_edges, across, side="right") - 1, 0, y_edges.size - 1)
    out = block_heights[np.ix_(row, col)]
    # taper to 0 over the segment's first and last 5 cm so the rubble starts and ends on the ground
    out[:, (u < 0.05) | (u > segment.length_m - 0.05)] = 0.0
    return out


def build_terrain_grid(course: Course, seed: int = 0, cell_m: float = 0.1) -> TerrainGrid:
    """Sample ``course`` on a grid of ``cell_m`` spacing.

    Args:
        course: A validated course.
        seed: Seed of the random parts (rubble, roughness).
        cell_m: Node spacing [m] (0.01-0.1 m). The default 10 cm keeps the heightfield coarse:
            MuJoCo tests a rim against every prism under its bounding box, so the collision
            cost grows with the inverse square of the spacing (2 cm cells gave 108 contacts on
            flat ground and 1x real time). From 5 to 10 cm the vehicle's collision time fell by
            a third and a whole episode step by 10-25 % (first 5 s of each shipped course);
            rubble blocks (0.1-0.3 m) keep at least one node each, risers stay vertical (boxes),
            and the shipped courses are driven as at 5 cm (see ``carote.vehicles.mjcf``).

    Returns:
        The grid, with a riser box for each step and stair.

    Raises:
        ConfigurationError: ``cell_m`` out of range.
    """
    if not 0.01 <= cell_m <= 0.1:
        raise ConfigurationError(f"cell_m must lie in [0.01, 0.1] m, got {cell_m!r}")
    ncol = round((course.length_m + 2.0 * APRON_M) / cell_m) + 1
    nrow = round(course.width_m / cell_m) + 1
    x: FloatArray = -APRON_M + cell_m * np.arange(ncol, dtype=np.float64)
    y: FloatArray = -0.5 * course.width_m + cell_m * np.arange(nrow, dtype=np.float64)
    heights = np.zeros((nrow, ncol))
    risers: list[RiserBox] = []
    start, level = 0.0, 0.0
    for index, segment in enumerate(course.segments):
        rng = np.random.default_rng([seed, index])
        end = start + segment.length_m
        last = index == len(course.segments) - 1
        mask = (x >= start - 1e-9) & ((x < end - 1e-9) | (last & (x <= end + 1e-9)))
        heights[:, mask] = _profile(segment, x[mask] - start, level, rng, y - y[0])
        if isinstance(segment, StepSegment | StairsSegment):
            n = 1 if isinstance(segment, StepSegment) else segment.count
            tread = segment.length_m / n
            for k in range(n):
                before = level + k * segment.height_m
                after = before + segment.height_m
                node = round((start + k * tread - x[0]) / cell_m)
                if after > before:  # the slope cell goes on the upper (after) side
                    heights[:, node] = before
                    x_min, x_max = x[node], x[node + 1]
                else:
                    x_min, x_max = x[node - 1], x[node]
                risers.append(
                    RiserBox(float(x[node]), float(x_min), float(x_max), max(before, after))
                )
        level += segment.rise_m()
        start = end
    heights[:, x > start + 1e-9] = level
    return TerrainGrid(course, seed, x, y, heights, tuple(risers))


def add_terrain_to_spec(
    spec: object, grid: TerrainGrid, contype: int = 0, conaffinity: int = 1
) -> None:
    """Add ``grid`` to a ``mujoco.MjSpec`` as heightfield ``terrain`` and boxes ``riser_<k>``.

    Args:
        spec: The ``mujoco.MjSpec`` to extend (its world body gets the geoms).
        grid: The terrain.
        contype: Collision type bits of the terrain geoms (0: they collide only with geoms whose
            ``contype`` matches their ``conaffinity``).
        conaffinity: Collision affinity bits of the terrain geoms.
    """
    import mujoco

    low = float(grid.heights_m.min())
    span = max(float(grid.heights_m.max()) - low, 1e-3)
    nrow, ncol = grid.heights_m.shape
    hfield = spec.add_hfield(  # type: ignore[attr-defined]
        name="terrain",
        nrow=nrow,
        ncol=ncol,
        size=[
            0.5 * (grid.x_m[-1] - grid.x_m[0]),
            0.5 * (grid.y_m[-1] - grid.y_m[0]),
            span,
            BASE_THICKNESS_M,
        ],
    )
    hfield.userdata = ((grid.heights_m - low) / span).ravel().tolist()
    world = spec.worldbody  # type: ignore[attr-defined]
    center = [0.5 * (grid.x_m[0] + grid.x_m[-1]), 0.5 * (grid.y_m[0] + grid.y_m[-1]), low]
    world.add_geom(
        name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain", pos=center,
        contype=contype, conaffinity=conaffinity, rgba=[0.55, 0.5, 0.45, 1.0],
    )  # fmt: skip
    half_y = 0.5 * (grid.y_m[-1] - grid.y_m[0])
    for k, box in enumerate(grid.risers):
        bottom = low - BASE_THICKNESS_M
        world.add_geom(
            name=f"riser_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * (box.x_max_m - box.x_min_m), half_y, 0.5 * (box.top_m - bottom)],
            pos=[0.5 * (box.x_min_m + box.x_max_m), center[1], 0.5 * (box.top_m + bottom)],
            contype=contype, conaffinity=conaffinity, rgba=[0.55, 0.5, 0.45, 1.0],
        )  # fmt: skip
