"""The dataset manifest: what was asked (configuration) and what each episode became.

``manifest.json`` sits beside the episode files and is rewritten atomically after every finished
episode, so it always describes the files present. It holds no wall-clock times: the same
request gives the same manifest on any number of workers.

Layout::

    {"format_version": 1,
     "config": {"course": {...}, "seed": S, "duration_s": ..., "sampling_rate_hz": 1000.0,
                "observer": {...}, "code": {"carote": ..., "mujoco": ..., "pinocchio": ...},
                "file_format": "parquet"},
     "episodes_requested": N,
     "episodes": [{"index": 0, "seed": ..., "file": "episode_00000.parquet" or null,
                   "status": "ok" | "diverged" | "flipped" | "error", "reason": "", ...}, ...],
     "counts": {"ok": ..., ...}, "complete": true}

A faulted episode (diverged, flipped over, or an exception) gets no file, only its entry and its
reason.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import carote
from carote.atomic_files import write_atomic
from carote.errors import InputError
from carote.terrain.course import Course, course_from_mapping, course_to_mapping
from carote.vehicles.episode_file import EPISODE_FILE_SUFFIX, EPISODE_FORMAT_VERSION
from carote.vehicles.mjcf import PHYSICS_DT_S

__all__ = [
    "MANIFEST_FORMAT_VERSION",
    "MANIFEST_NAME",
    "DatasetConfig",
    "DatasetError",
    "check_same_config",
    "code_versions",
    "course_of_manifest",
    "dataset_config",
    "episode_file_name",
    "read_manifest",
    "write_manifest",
]

#: File name of the manifest inside a dataset folder.
MANIFEST_NAME = "manifest.json"
#: Version of the manifest layout.
MANIFEST_FORMAT_VERSION = 1


class DatasetError(InputError):
    """A dataset folder holds something other than the dataset asked for, or is unreadable."""


@dataclass(frozen=True)
class DatasetConfig:
    """Everything that determines a dataset's episode files (compared when a run resumes).

    Attributes:
        course: ``{"name": ..., "table": ...}``: the course's name and its TOML-shaped table
            (:func:`~carote.terrain.course.course_to_mapping`; drive parameters included).
        seed: The dataset seed.
        duration_s: Simulated time per episode [s].
        sampling_rate_hz: Recording rate [Hz] (the physics rate).
        observer: The residual generator's settings.
        code: Versions of the code that simulates and writes (carote, mujoco, pinocchio, pyarrow,
            episode file format).
        file_format: ``"parquet"`` (:mod:`carote.vehicles.episode_file`).
    """

    course: dict[str, Any]
    seed: int
    duration_s: float
    sampling_rate_hz: float
    observer: dict[str, Any]
    code: dict[str, str]
    file_format: str = "parquet"

    def as_json(self) -> dict[str, Any]:
        """Plain JSON data (tuples become lists, as a round trip through the file gives)."""
        converted: dict[str, Any] = json.loads(json.dumps(asdict(self)))
        return converted


def code_versions() -> dict[str, str]:
    """Versions of what an episode file's bytes depend on, in this process.

    Carote, MuJoCo and Pinocchio make the numbers; pyarrow writes them (its version is in the
    Parquet footer).
    """
    import mujoco
    import pinocchio
    import pyarrow

    return {
        "carote": carote.__version__,
        "mujoco": str(mujoco.__version__),
        "pinocchio": str(pinocchio.__version__),
        "pyarrow": str(pyarrow.__version__),
        "episode_format": str(EPISODE_FORMAT_VERSION),
    }


def dataset_config(
    course: Course, seed: int, duration_s: float, observer: dict[str, Any]
) -> DatasetConfig:
    """The configuration of a dataset of ``course`` (code versions read from this process)."""
    return DatasetConfig(
        course={"name": course.name, "table": course_to_mapping(course)},
        seed=seed,
        duration_s=duration_s,
        sampling_rate_hz=1.0 / PHYSICS_DT_S,
        observer=observer,
        code=code_versions(),
    )


def course_of_manifest(manifest: dict[str, Any]) -> Course:
    """The course a dataset was made on, re-validated from its manifest.

    Raises:
        DatasetError: The manifest has no course table.
        ScenarioError: The stored table is not a valid course.
    """
    course = manifest.get("config", {}).get("course", {})
    if not isinstance(course, dict) or "table" not in course:
        raise DatasetError("manifest has no config.course.table (a manifest of another version?)")
    return course_from_mapping(course["table"], str(course.get("name", "course")))


def episode_file_name(index: int) -> str:
    """``episode_00042.parquet`` for index 42."""
    return f"episode_{index:05d}{EPISODE_FILE_SUFFIX}"


def read_manifest(folder: Path) -> dict[str, Any] | None:
    """The manifest of ``folder``, or None when there is none yet.

    Raises:
        DatasetError: The manifest exists but is not a readable manifest of this format.
    """
    path = folder / MANIFEST_NAME
    if not path.exists():
        return None
    try:
        manifest: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{path}: not a readable dataset manifest ({exc})") from exc
    version = manifest.get("format_version") if isinstance(manifest, dict) else None
    if version != MANIFEST_FORMAT_VERSION:
        raise DatasetError(
            f"{path}: manifest format_version {version!r}, expected {MANIFEST_FORMAT_VERSION}"
        )
    return manifest


def check_same_config(folder: Path, existing: dict[str, Any], asked: DatasetConfig) -> None:
    """Refuse to resume into a folder whose dataset was made with other settings.

    Raises:
        DatasetError: Naming the first key that differs, with both values.
    """
    stored = existing.get("config", {})
    wanted = asked.as_json()
    for key, value in wanted.items():
        if stored.get(key) != value:
            raise DatasetError(
                f"{folder / MANIFEST_NAME}: config key {key!r} is {stored.get(key)!r} in the "
                f"existing dataset but {value!r} now; resume with the same settings or choose "
                "another --out"
            )


def write_manifest(
    folder: Path, config: DatasetConfig, requested: int, entries: dict[int, dict[str, Any]]
) -> Path:
    """Write the manifest atomically (entries sorted by index; counts by status).

    Returns:
        The manifest's path.
    """
    counts: dict[str, int] = {}
    for entry in entries.values():
        counts[entry["status"]] = counts.get(entry["status"], 0) + 1
    document = {
        "format_version": MANIFEST_FORMAT_VERSION,
        "config": config.as_json(),
        "episodes_requested": requested,
        "episodes": [entries[k] for k in sorted(entries)],
        "counts": dict(sorted(counts.items())),
        "complete": all(k in entries for k in range(requested)),
    }
    text = json.dumps(document, indent=2, sort_keys=True) + "\n"
    path = folder / MANIFEST_NAME
    write_atomic(path, text.encode())
    return path
