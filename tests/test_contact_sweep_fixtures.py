"""Helpers (no tests): a tiny synthetic dataset collection for the contact sweep's tests.

Each episode holds a 1 kHz residual per flipper from :func:`carote.contact.synthetic_residual`
and the matching contact tags; the other signals are smooth random walks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from carote.contact import synthetic_residual
from carote.datasets.manifest import MANIFEST_FORMAT_VERSION, MANIFEST_NAME
from carote.vehicles.episode import EpisodeRecord
from carote.vehicles.episode_file import save_episode

NAMES = ("flipper_front_left", "flipper_rear_left", "flipper_front_right", "flipper_rear_right")


def synthetic_record(seed: int, samples: int = 3000) -> EpisodeRecord:
    """An episode record of ``samples`` steps at 1 kHz with synthetic residuals and tags."""
    rng = np.random.default_rng(seed)
    residual = np.zeros((samples, 4))
    contact = np.zeros((samples, 4), dtype=bool)
    for flipper in range(4):
        made = synthetic_residual(max(samples / 1000.0, 1.0), 1000.0, seed=10 * seed + flipper)
        residual[:, flipper] = made.residual[:samples]
        contact[:, flipper] = made.tags[:samples] > 0.5

    def walk(*shape: int) -> np.ndarray:
        return np.cumsum(rng.normal(0.0, 0.01, (samples, *shape)), axis=0)

    zeros4 = np.zeros((samples, 4))
    return EpisodeRecord(
        time_s=np.arange(samples) * 1e-3,
        track_command_mps=np.full((samples, 2), 0.3),
        track_speed_mps=0.3 + walk(2),
        flipper_reference_rad=zeros4,
        flipper_angle_rad=walk(4),
        flipper_rate_radps=walk(4),
        flipper_torque_nm=zeros4,
        base_position_m=walk(3),
        base_quaternion_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (samples, 1)),
        base_linear_velocity_mps=walk(3),
        base_angular_velocity_radps=walk(3),
        contact_force_n=np.zeros((samples, 4, 3)),
        contact_normal_force_n=zeros4,
        external_torque_nm=zeros4,
        contact_raw=contact,
        contact=contact,
        residual_nm=residual,
        course="synthetic",
        seed=seed,
        dt_s=1e-3,
        flipper_names=NAMES,
    )


def write_collection(
    root: Path, courses: tuple[str, ...] = ("a", "b", "c"), episodes: int = 2
) -> Path:
    """A collection ``root`` with one dataset folder per course, ``episodes`` episodes each."""
    for c, course in enumerate(courses):
        folder = root / course
        folder.mkdir(parents=True)
        entries = []
        for index in range(episodes):
            seed = 100 * c + index
            name = f"episode_{index:05d}.npz"
            save_episode(folder / name, synthetic_record(seed))
            entries.append({"index": index, "seed": seed, "file": name, "status": "ok"})
        manifest = {
            "format_version": MANIFEST_FORMAT_VERSION,
            "config": {"course": {"name": course, "table": {}}},
            "episodes": entries,
        }
        (folder / MANIFEST_NAME).write_text(json.dumps(manifest), encoding="utf-8")
    return root
