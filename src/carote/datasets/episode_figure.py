"""Figure 4.3's equivalent for one episode: residuals with contact shaded, and an image strip.

:func:`show_episode` writes two PNG files (atomically):

- ``<episode>_residuals.png``: per flipper, the observer's residual and the true external joint
  torque [N m] over time, with the debounced contact intervals shaded;
- ``<episode>_strip.png``: offscreen MuJoCo renderings of the vehicle on its course at evenly
  spaced times (the base pose and flipper angles of the record; the wheels' spin is not
  recorded and is drawn at zero).

The terrain is rebuilt from the course and the episode's seed: the course comes from the
dataset's ``manifest.json`` beside the episode file, or else from the shipped course of the
episode's course name.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.atomic_files import write_atomic
from carote.datasets.manifest import course_of_manifest, read_manifest
from carote.errors import ConfigurationError, InputError, RenderingError
from carote.experiments.outputs import prepare_output_folder
from carote.terrain.course import Course, load_course, shipped_course_names
from carote.vehicles.episode import EpisodeRecord
from carote.vehicles.episode_file import load_episode

__all__ = ["contact_intervals", "episode_course", "render_episode_strip", "show_episode"]


def contact_intervals(
    labels: npt.ArrayLike, time_s: npt.ArrayLike, dt_s: float
) -> list[tuple[float, float]]:
    """The ``[start, end)`` times [s] of the runs where ``labels`` (n,) is true.

    A run of samples ``a .. b`` covers ``[t_a, t_b + dt)``: each sample holds for one step.

    Args:
        labels: One boolean per sample.
        time_s: Sample times [s], (n,).
        dt_s: Sample time [s].
    """
    flags = np.asarray(labels, dtype=bool)
    t = np.asarray(time_s, dtype=np.float64)
    step = float(dt_s)
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[a]), float(t[b - 1]) + step) for a, b in zip(starts, ends, strict=True)]


def episode_course(path: Path, record: EpisodeRecord) -> Course:
    """The course of the episode at ``path``: the dataset manifest's, or the shipped one.

    Raises:
        InputError: Neither a manifest beside the file nor a shipped course of that name.
    """
    manifest = read_manifest(path.parent)
    if manifest is not None:
        return course_of_manifest(manifest)
    if record.course in shipped_course_names():
        return load_course(record.course)
    raise InputError(
        f"{path}: cannot rebuild course {record.course!r}: no manifest.json beside the file and "
        f"no shipped course of that name ({', '.join(shipped_course_names())})"
    )


def _save_png(figure: Any, path: Path) -> None:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    write_atomic(path, buffer.getvalue())


def _residual_figure(record: EpisodeRecord, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = record.time_s
    figure, axes = plt.subplots(4, 1, sharex=True, figsize=(9.0, 7.5))
    for j, axis in enumerate(axes):
        for start, end in contact_intervals(record.contact[:, j], t, record.dt_s):
            axis.axvspan(start, end, color="tab:orange", alpha=0.25, linewidth=0)
        axis.plot(t, record.external_torque_nm[:, j], color="0.55", lw=0.8, label="true tau_ext")
        axis.plot(t, record.residual_nm[:, j], color="tab:blue", lw=1.0, label="residual r")
        axis.set_ylabel(f"{record.flipper_names[j].removeprefix('flipper_')}\n[N m]")
        axis.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncols=2)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle(
        f"{record.course}, seed {record.seed}: flipper residuals, contact shaded "
        f"({record.flipper_profile} profile, {record.status})"
    )
    _save_png(figure, path)
    plt.close(figure)


def render_episode_strip(
    record: EpisodeRecord,
    course: Course,
    frames: int,
    width: int = 320,
    height: int = 240,
) -> tuple[list[npt.NDArray[np.uint8]], list[float]]:
    """Offscreen RGB images ``(height, width, 3)`` of the vehicle at ``frames`` evenly spaced times.

    Returns:
        The images and their times [s].

    Raises:
        RenderingError: No OpenGL platform (set ``MUJOCO_GL`` to ``egl`` or ``osmesa``).
    """
    from carote.sim.gl_platform import choose_gl_platform

    choose_gl_platform()  # before MuJoCo's first import
    import mujoco

    from carote.vehicles.simulation import build_vehicle_scene

    scene = build_vehicle_scene(course, seed=record.seed)
    model = scene.model
    data = mujoco.MjData(model)
    # the MJCF has no lights: brighten the viewer's headlight
    model.vis.headlight.ambient[:] = 0.45  # type: ignore[attr-defined]
    model.vis.headlight.diffuse[:] = 0.6  # type: ignore[attr-defined]
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # GL platforms fail in many ways (FatalError, GLFWError, ...)
        raise RenderingError(
            f"offscreen rendering failed ({exc}); on a headless machine set MUJOCO_GL=egl or "
            "MUJOCO_GL=osmesa before MuJoCo is first imported"
        ) from exc
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = 2.2, 60.0, -20.0
    picks = np.linspace(0, record.samples - 1, frames).round().astype(int)
    images, times = [], []
    try:
        for k in picks:
            data.qpos[:] = model.qpos0  # type: ignore[attr-defined]
            data.qpos[:3] = record.base_position_m[k]
            data.qpos[3:7] = record.base_quaternion_wxyz[k]
            data.qpos[list(scene.flipper_qpos)] = record.flipper_angle_rad[k]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = record.base_position_m[k]
            renderer.update_scene(data, camera)
            images.append(np.array(renderer.render(), dtype=np.uint8))
            times.append(float(record.time_s[k]))
    finally:
        renderer.close()
    return images, times


def _strip_figure(images: list[npt.NDArray[np.uint8]], times: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(images), figsize=(2.6 * len(images), 2.3))
    for axis, image, t in zip(np.atleast_1d(axes), images, times, strict=True):
        axis.imshow(image)
        axis.set_title(f"t = {t:.1f} s", fontsize=9)
        axis.axis("off")
    _save_png(figure, path)
    plt.close(figure)


def show_episode(episode: str | Path, out: str | Path, frames: int = 6) -> list[Path]:
    """Write the residual figure and the image strip of the episode file ``episode`` into ``out``.

    Args:
        episode: An episode file (of a dataset, or saved by ``save_episode``).
        out: Output folder (created).
        frames: Images in the strip (1-20).

    Returns:
        The paths written (the residual figure first).

    Raises:
        InputError: An unreadable episode file, or a course that cannot be rebuilt.
        ConfigurationError: ``frames`` out of range.
        RenderingError: No OpenGL platform for the strip (the residual figure is written).
    """
    if isinstance(frames, bool) or not isinstance(frames, int) or not 1 <= frames <= 20:
        raise ConfigurationError(f"--frames must be an integer in [1, 20], got {frames!r}")
    path = Path(episode)
    record = load_episode(path)
    if record.samples == 0:
        raise InputError(f"{path}: the episode has no samples")
    course = episode_course(path, record)
    folder = prepare_output_folder(out)
    residuals = folder / f"{path.stem}_residuals.png"
    _residual_figure(record, residuals)
    images, times = render_episode_strip(record, course, frames)
    strip = folder / f"{path.stem}_strip.png"
    _strip_figure(images, times, strip)
    return [residuals, strip]
