"""Named dataset presets: a *collection*, one dataset folder per course, built by one command.

``carote contact dataset --preset default --out DIR`` builds ``DIR/<course>/`` for each course of
the preset (each folder an ordinary dataset with its own ``manifest.json``: the layout that
:func:`carote.datasets.dataset_episodes` reads, and that a held-out-course split needs), plus
``DIR/collection.json`` naming the preset, its seed and its courses. Each folder is built and
resumed exactly as by ``--course C --episodes N``, course after course; the dataset seed of the
k-th course is ``seed + k`` (so the operator's draws differ between courses).

Presets:

- ``default``: the classifier's training data, every shipped course driven for its whole course
  duration (flat and step 20 s, mixed, rubble and stairs 30 s: the time the operator needs to
  cross the course's obstacles), :data:`DEFAULT_EPISODES_PER_COURSE` episodes each, 1040 s of
  driving in all. Why this size: at 1 kHz a course gives 160-240 s, i.e. 1250-1900 windows of
  256 samples (the thesis's best N = 8) at 50 % overlap per flipper, 5000-7500 for the four
  flippers, and 20 000-30 000 from the four courses a held-out-course split trains on; eight
  episodes are eight groups per course for folds grouped by episode. On the collection of
  seed 0 the flippers touch the terrain in 18-32 % of the samples (flat 18 %, rubble 19 %,
  step 23 %, stairs 26 %, mixed 32 %), a prior far from both ends. It built in 14.4 minutes
  with two workers on the two-core machine shared with other jobs (load average 12-14);
  ``docs/datasets.md`` has the measurement. A learning curve in the classifier issue says
  whether more would help.
- ``smoke``: one 1 s episode per shipped course, to try the pipeline end to end in seconds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from carote.atomic_files import write_atomic
from carote.datasets.episode_task import ObserverSettings, simulate_episode
from carote.datasets.generate import DatasetSummary, Simulate, generate_dataset
from carote.errors import ConfigurationError
from carote.terrain.course import load_course

__all__ = [
    "COLLECTION_NAME",
    "DATASET_PRESETS",
    "DEFAULT_EPISODES_PER_COURSE",
    "SHIPPED_COURSES",
    "DatasetPreset",
    "PresetCourse",
    "dataset_preset",
    "generate_collection",
]

#: File name of the collection's description inside its folder.
COLLECTION_NAME = "collection.json"
#: The shipped courses the presets drive (a test keeps this equal to the shipped set).
SHIPPED_COURSES = ("flat", "mixed", "rubble", "stairs", "step")
#: Episodes per course of the ``default`` preset (see the module docstring).
DEFAULT_EPISODES_PER_COURSE = 8


@dataclass(frozen=True)
class PresetCourse:
    """One course of a preset.

    Attributes:
        course: A shipped course name (or a course file path).
        episodes: Episodes of that course (>= 1).
        duration_s: Simulated time per episode [s]; None takes the course's own.
    """

    course: str
    episodes: int
    duration_s: float | None = None


@dataclass(frozen=True)
class DatasetPreset:
    """A named collection: which courses, how many episodes, how long.

    Attributes:
        name: The preset's name (``--preset``).
        description: One line about it.
        courses: Its courses, in build order (each gets ``DIR/<course name>/``).
    """

    name: str
    description: str
    courses: tuple[PresetCourse, ...]

    @property
    def episodes(self) -> int:
        """Episodes of the whole collection."""
        return sum(entry.episodes for entry in self.courses)

    def simulated_s(self) -> float:
        """Simulated time [s] of the whole collection (reads the courses' durations)."""
        return sum(
            entry.episodes
            * (
                load_course(entry.course).drive.duration_s
                if entry.duration_s is None
                else entry.duration_s
            )
            for entry in self.courses
        )


#: The presets by name (see the module docstring).
DATASET_PRESETS: dict[str, DatasetPreset] = {
    "default": DatasetPreset(
        "default",
        "the classifier's training data: every shipped course, "
        f"{DEFAULT_EPISODES_PER_COURSE} whole-course episodes each",
        tuple(PresetCourse(name, DEFAULT_EPISODES_PER_COURSE) for name in SHIPPED_COURSES),
    ),
    "smoke": DatasetPreset(
        "smoke",
        "one 1 s episode per shipped course (a quick end-to-end check)",
        tuple(PresetCourse(name, 1, 1.0) for name in SHIPPED_COURSES),
    ),
}


def dataset_preset(name: str) -> DatasetPreset:
    """The preset called ``name``.

    Raises:
        ConfigurationError: An unknown name (the message lists the valid ones).
    """
    if name not in DATASET_PRESETS:
        raise ConfigurationError(
            f"--preset {name!r} is not a dataset preset; valid: {', '.join(DATASET_PRESETS)}"
        )
    return DATASET_PRESETS[name]


def generate_collection(
    preset: DatasetPreset,
    out: str | Path,
    seed: int = 0,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    observer: ObserverSettings | None = None,
    progress: bool = True,
    simulate: Simulate = simulate_episode,
) -> list[DatasetSummary]:
    """Build (or resume) ``preset`` under ``out``: ``out/<course>/`` per course.

    Args:
        preset: The preset.
        out: Collection folder (created).
        seed: Base seed (>= 0); course k's dataset seed is ``seed + k``.
        workers: Worker processes of the local cluster (None: one per core; 0: no Dask).
        scheduler: Address of an existing Dask scheduler.
        observer: The residual generator (default: floating-base reading, K = 50 1/s).
        progress: Show a progress bar per course.
        simulate: The task function (tests inject faults here).

    Returns:
        One summary per course, in the preset's order.

    Raises:
        ConfigurationError: A bad seed or worker count; ScenarioError: a course that does not
            load; DatasetError: a course folder that holds a dataset of other settings.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigurationError(f"--seed must be an integer >= 0, got {seed!r}")
    folder = Path(out)
    courses = [load_course(entry.course) for entry in preset.courses]  # all checked first
    names = [course.name for course in courses]
    if len(set(names)) != len(names):
        raise ConfigurationError(f"preset {preset.name!r} names a course twice: {names}")
    folder.mkdir(parents=True, exist_ok=True)
    description = {
        "preset": preset.name,
        "description": preset.description,
        "seed": seed,
        "courses": [
            {"course": course.name, "folder": course.name, "seed": seed + k,
             "episodes": entry.episodes,
             "duration_s": course.drive.duration_s if entry.duration_s is None
             else entry.duration_s}
            for k, (entry, course) in enumerate(zip(preset.courses, courses, strict=True))
        ],
    }  # fmt: skip
    write_atomic(
        folder / COLLECTION_NAME,
        (json.dumps(description, indent=2, sort_keys=True) + "\n").encode(),
    )
    summaries = []
    for k, (entry, course) in enumerate(zip(preset.courses, courses, strict=True)):
        summaries.append(
            generate_dataset(
                course,
                entry.episodes,
                seed + k,
                folder / course.name,
                workers=workers,
                scheduler=scheduler,
                duration_s=entry.duration_s,
                observer=observer,
                progress=progress,
                simulate=simulate,
            )
        )
    return summaries
