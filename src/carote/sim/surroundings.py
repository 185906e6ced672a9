"""Visual-only texture around the target, so that the eye-in-hand camera sees more than one plane.

A bare scene shows the camera its target's tag and an untextured floor: every trackable feature
lies on the tag's plane, a degenerate set-up for the relative pose of two views (chapter 5; the
homography's twins) with baselines of millimetres. :func:`add_surroundings` gives the floor a
procedural concrete texture, stands a textured backdrop wall behind the target (facing the tag's
side, :data:`WALL_DISTANCE_M` behind it) and puts a textured stand under the target and three
low textured crates on the floor near it, so features lie at many depths and on several planes.

Everything added is visual only (``contype = conaffinity = 0``, static geoms of the world body):
the physics, the controller's obstacles and so every ground-truth run are unchanged. The stand is
narrower than the target and lies behind the tag's plane, and the crates' tops are at most
:data:`CRATE_TOP_MAX_M` above the floor, below any line of sight from a camera higher than that to
the tag; the wall is a plane (one-sided), behind the target from every viewpoint that sees the
tag. The textures are band-limited noise made here by NumPy (no file, no download), with no
black-on-white squares that a fiducial detector could decode.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["CRATE_TOP_MAX_M", "SURROUNDINGS_PREFIX", "add_surroundings", "noise_texture"]

#: Prefix of every geom, texture and material name of the surroundings (reserved: no obstacle
#: may take it).
SURROUNDINGS_PREFIX = "surroundings_"
#: Highest top of a crate above the floor [m].
CRATE_TOP_MAX_M = 0.12
#: Side of the floor's texture tile [m] (it repeats with this period).
FLOOR_TILE_M = 1.0
#: Texels across the floor's tile (2 mm a texel).
FLOOR_TEXELS = 512
#: Side of a crate's texture tile [m].
CRATE_TILE_M = 0.25
#: Texels across a crate's tile (2 mm a texel).
CRATE_TEXELS = 128
#: Half the side of the stand's square section [m] (the target is 0.06 m wide).
STAND_HALF_SIDE_M = 0.015
#: Crates near the target: centre offset in the floor plane from the target [m] and half sizes
#: (x, y, z) [m]; each stands on the floor.
CRATES = (
    ((0.22, 0.24), (0.07, 0.05, 0.06)),
    ((0.30, -0.20), (0.05, 0.09, 0.045)),
    ((-0.05, -0.34), (0.06, 0.06, 0.05)),
)
#: Distance of the backdrop wall behind the target's centre, along the tag's normal away from
#: the viewer (``+x``) [m], and its half width (along ``y``) and half height [m]. At 1.2 m it
#: stands behind the free camera of the image strips (:func:`carote.sim.render_configurations`,
#: 2.2 m from the target at azimuth 120 deg, 1 m further along ``+x``), so it hides nothing there.
WALL_DISTANCE_M = 1.2
WALL_HALF_WIDTH_M = 1.5
WALL_HALF_HEIGHT_M = 0.75
#: Side of the wall's texture tile [m] and its texels (8 mm a texel).
WALL_TILE_M = 2.0
WALL_TEXELS = 256


def noise_texture(
    texels: int,
    seed: int,
    tint: tuple[float, float, float],
    finest_texels: float = 3.0,
    coarsest_texels: float = 24.0,
) -> npt.NDArray[np.uint8]:
    """A tileable RGB texture ``(texels, texels, 3)`` of band-limited noise, uint8.

    White noise is filtered in the Fourier domain to wavelengths between ``finest_texels`` and
    ``coarsest_texels`` (an amplitude of ``1 / f`` inside the band, so blobs of all sizes in
    it), normalized, and its contrast shaped by ``tanh`` so blobs have sharp edges (corners to
    track). Grey levels stay within about 50-210, mid-grey mottling rather than black and white.

    Args:
        texels: Side of the square texture [texels].
        seed: Seed of the noise.
        tint: RGB factors in ``[0, 1]`` applied to the grey pattern.
        finest_texels: Shortest wavelength kept [texels].
        coarsest_texels: Longest wavelength kept [texels].
    """
    rng = np.random.default_rng(seed)
    frequencies = np.fft.fftfreq(texels)
    radius = np.hypot(frequencies[:, np.newaxis], frequencies[np.newaxis, :])
    band = (radius >= 1.0 / coarsest_texels) & (radius <= 1.0 / finest_texels)
    gain = np.where(band, 1.0 / np.maximum(radius, 1e-12), 0.0)
    field = np.fft.ifft2(np.fft.fft2(rng.standard_normal((texels, texels))) * gain).real
    field = (field - field.mean()) / max(float(field.std()), 1e-12)
    grey = 130.0 + 80.0 * np.tanh(1.5 * field)
    rgb = grey[:, :, np.newaxis] * np.asarray(tint, dtype=np.float64)[np.newaxis, np.newaxis, :]
    return np.asarray(np.clip(np.rint(rgb), 0, 255), dtype=np.uint8)


@functools.lru_cache(maxsize=8)
def _texture_bytes(texels: int, seed: int, tint: tuple[float, float, float]) -> bytes:
    """:func:`noise_texture`'s bytes, made once per process (every scene build reuses them)."""
    return noise_texture(texels, seed, tint).tobytes()


def _material(
    spec: Any, name: str, texels: int, seed: int, tint: tuple[float, float, float], per_metre: float
) -> None:
    """Add a noise texture and a material ``name`` repeating it ``per_metre`` times a metre."""
    import mujoco

    texture = spec.add_texture(
        name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=texels, height=texels, nchannel=3
    )
    texture.data = _texture_bytes(texels, seed, tint)
    material = spec.add_material(name=name)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    material.texuniform = True
    material.texrepeat = np.array([per_metre, per_metre])
    material.specular = 0.1


def add_surroundings(spec: Any, target: npt.ArrayLike, target_half_side_m: float) -> None:
    """Texture the floor and add the stand, the backdrop wall and crates around ``target`` [m].

    Visual only (no contact, no obstacle of the controller). Their geoms, textures and materials
    are named ``surroundings_*`` (:data:`SURROUNDINGS_PREFIX`, refused as an obstacle's name), so
    no obstacle's name clashes with them. They enlarge the
    model's extent (``model.stat.extent`` 2.15 -> 3.45 m for the default target), which moves
    MuJoCo's default near clip and free-camera framing; the crates (not the wall) are seen by
    the free camera of the figure image strips.

    Args:
        spec: The ``mujoco.MjSpec`` of the youBot scene (its floor geom is named ``floor``).
        target: Centre of the target's cube in the world [m] ``(3,)``.
        target_half_side_m: Half the side of the target's cube [m].
    """
    import mujoco

    centre = np.asarray(target, dtype=np.float64)
    _material(
        spec,
        "surroundings_concrete",
        FLOOR_TEXELS,
        11,
        (1.0, 0.97, 0.92),
        1.0 / FLOOR_TILE_M,
    )
    floor = next((geom for geom in spec.geoms if geom.name == "floor"), None)
    if floor is not None:
        floor.material = "surroundings_concrete"
        floor.rgba = np.array([1.0, 1.0, 1.0, 1.0])
    _material(spec, "surroundings_wood", CRATE_TEXELS, 12, (0.95, 0.75, 0.5), 1.0 / CRATE_TILE_M)
    visual = {"contype": 0, "conaffinity": 0, "material": "surroundings_wood"}
    bottom = float(centre[2]) - target_half_side_m
    if bottom > 0.01:
        spec.worldbody.add_geom(
            name="surroundings_stand",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=np.array([STAND_HALF_SIDE_M, STAND_HALF_SIDE_M, bottom / 2.0]),
            pos=np.array([centre[0], centre[1], bottom / 2.0]),
            rgba=np.array([1.0, 1.0, 1.0, 1.0]),
            **visual,
        )
    _material(spec, "surroundings_plaster", WALL_TEXELS, 13, (0.8, 0.85, 0.95), 1.0 / WALL_TILE_M)
    # A plane's normal is its local z: turned by -90 deg about y it faces the viewer (-x), its
    # local x along the world's z and its local y along the world's y.
    spec.worldbody.add_geom(
        name="surroundings_backdrop",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=np.array([WALL_HALF_HEIGHT_M, WALL_HALF_WIDTH_M, 0.1]),
        pos=np.array([centre[0] + WALL_DISTANCE_M, centre[1], WALL_HALF_HEIGHT_M]),
        quat=np.array([np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0]),
        rgba=np.array([1.0, 1.0, 1.0, 1.0]),
        **{**visual, "material": "surroundings_plaster"},
    )
    for index, ((dx, dy), half) in enumerate(CRATES):
        spec.worldbody.add_geom(
            name=f"surroundings_crate_{index}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=np.asarray(half, dtype=np.float64),
            pos=np.array([centre[0] + dx, centre[1] + dy, half[2]]),
            rgba=np.array([1.0, 1.0, 1.0, 1.0]),
            **visual,
        )
