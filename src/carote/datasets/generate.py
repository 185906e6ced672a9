"""Dataset generation: one episode per Dask task, files and manifest written atomically, resumable.

Engines:

- ``workers=0``: in this process, one episode after the other (no Dask; the reference run);
- ``scheduler=None`` (default): a ``dask.distributed.LocalCluster`` of ``workers`` processes on
  the loopback interface, one thread each (default: one per CPU core);
- ``scheduler="tcp://host:8786"``: an existing cluster. Its workers need carote and its
  dependencies installed; they need no shared file system, since a task returns the episode
  file's bytes and this process writes them.

Resuming: a folder with a manifest of the same configuration (course, seed, duration, observer,
code versions) is continued; an episode counts as finished when the manifest lists it and, for a
successful one, its file is present with the recorded SHA-256; a diverged or flipped episode
is final (it would fault again), an ``"error"`` one is run again. Stale temporary files from a
killed run are removed first. A worker that dies mid-episode is the scheduler's business: it
runs the task again on another worker; a task that kills ``distributed.scheduler.allowed-failures``
(3) workers in a row is flagged in the manifest as ``"error"`` with the reason.

Determinism: an episode depends only on the course, its seed (:func:`episode_seed`) and the
settings, and MuJoCo and Pinocchio run single-threaded, so the files are bit-identical whatever
the number of workers or the order of completion.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from carote.atomic_files import write_atomic
from carote.dask_cluster import dask_client
from carote.datasets.episode_task import (
    EpisodeOutcome,
    EpisodeTask,
    ObserverSettings,
    episode_seed,
    simulate_episode,
)
from carote.datasets.manifest import (
    DatasetConfig,
    check_same_config,
    dataset_config,
    episode_file_name,
    read_manifest,
    write_manifest,
)
from carote.errors import ConfigurationError
from carote.job_progress import job_progress
from carote.terrain.course import Course

__all__ = ["DatasetSummary", "generate_dataset"]

Simulate = Callable[[EpisodeTask], EpisodeOutcome]


@dataclass(frozen=True)
class DatasetSummary:
    """What a call to :func:`generate_dataset` did.

    Attributes:
        folder: The dataset folder.
        requested: Episodes asked for.
        skipped: Episodes already finished (resumed run).
        ran: Episodes run by this call.
        counts: Episodes by status over the whole dataset.
        simulated_s: Simulated time [s] of the episodes run by this call.
        wall_s: Wall-clock time [s] of this call.
        engine: ``"serial"``, ``"local:K"`` or the scheduler's address.
    """

    folder: Path
    requested: int
    skipped: int
    ran: int
    counts: dict[str, int]
    simulated_s: float
    wall_s: float
    engine: str

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of this call (all workers together)."""
        return self.simulated_s / self.wall_s if self.wall_s > 0.0 else math.nan


def _entry(outcome: EpisodeOutcome) -> dict[str, Any]:
    return {
        "index": outcome.index,
        "seed": outcome.seed,
        "file": episode_file_name(outcome.index) if outcome.payload else None,
        "status": outcome.status,
        "reason": outcome.reason,
        "samples": outcome.samples,
        "simulated_s": round(outcome.simulated_s, 9),
        "sha256": outcome.sha256,
        "plan": outcome.plan,
        "deepest_penetration_m": outcome.deepest_penetration_m,
    }


def _finished(folder: Path, manifest: dict[str, Any] | None) -> dict[int, dict[str, Any]]:
    """Entries of the manifest whose episode needs no rerun."""
    done: dict[int, dict[str, Any]] = {}
    for entry in (manifest or {}).get("episodes", []):
        if entry.get("status") in ("diverged", "flipped"):
            done[int(entry["index"])] = entry  # deterministic faults: rerunning repeats them
            continue
        if entry.get("status") != "ok":
            continue  # an "error" (exception, lost workers) is tried again
        path = folder / str(entry.get("file"))
        if path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"]:
            done[int(entry["index"])] = entry
    return done


def _serial(simulate: Simulate, tasks: list[EpisodeTask]) -> Iterator[EpisodeOutcome]:
    for task in tasks:
        yield simulate(task)


def _check(episodes: int, seed: int, workers: int | None, duration_s: float) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ConfigurationError(f"--episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigurationError(f"--seed must be an integer >= 0, got {seed!r}")
    if workers is not None and (not isinstance(workers, int) or workers < 0):
        raise ConfigurationError(f"--workers must be an integer >= 0, got {workers!r}")
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ConfigurationError(f"--duration must be > 0 [s], got {duration_s!r}")


def generate_dataset(
    course: Course,
    episodes: int,
    seed: int,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    duration_s: float | None = None,
    observer: ObserverSettings | None = None,
    progress: bool = True,
    simulate: Simulate = simulate_episode,
) -> DatasetSummary:
    """Generate (or resume) a dataset of ``episodes`` episodes of ``course`` in ``out``.

    Args:
        course: The course (its drive table sets the operator; see :func:`run_episode`).
        episodes: Number of episodes N (>= 1); a resumed run may ask for more than before.
        seed: Dataset seed (>= 0); episode i is seeded ``episode_seed(seed, i)``.
        out: Dataset folder (created).
        workers: Worker processes of the local cluster (None: one per CPU core; 0: no Dask).
        scheduler: Address of an existing Dask scheduler (then ``workers`` is ignored).
        duration_s: Simulated time per episode [s]; None takes the course's.
        observer: The residual generator (default: floating-base reading, K = 50 1/s).
        progress: Show a progress bar over the episodes (rich, on stderr).
        simulate: The task function (the default runs :func:`simulate_episode`; tests inject
            faults here).

    Returns:
        The summary.

    Raises:
        ConfigurationError: A bad count, seed, worker count or duration.
        DatasetError: ``out`` holds a dataset of other settings, or an unreadable manifest.
    """
    start = time.perf_counter()
    duration = course.drive.duration_s if duration_s is None else float(duration_s)
    _check(episodes, seed, workers, duration)
    settings = observer or ObserverSettings()
    folder = Path(out)
    manifest = read_manifest(folder) if folder.is_dir() else None
    stored = ((manifest or {}).get("config") or {}).get("observer")
    config: DatasetConfig = dataset_config(course, seed, duration, settings.resumed_entry(stored))
    if manifest is not None:
        check_same_config(folder, manifest, config)
    entries = _finished(folder, manifest)
    requested = episodes
    skipped = sum(1 for k in entries if k < episodes)
    tasks = [
        EpisodeTask(
            i, episode_seed(seed, i), course, duration, settings, tuple(sorted(config.code.items()))
        )
        for i in range(episodes)
        if i not in entries
    ]
    simulated = 0.0
    # the engine starts (or the scheduler is reached) before anything is written
    with _engine(workers if tasks else 0, scheduler if tasks else None) as (submit_all, engine):
        folder.mkdir(parents=True, exist_ok=True)
        for stale in folder.glob(".*.tmp"):
            stale.unlink(missing_ok=True)  # left by a killed run
        write_manifest(folder, config, requested, entries)
        outcomes = submit_all(simulate, tasks)
        with _progress(progress, skipped, requested, course.name) as advance:
            for outcome in outcomes:
                if outcome.payload:
                    write_atomic(folder / episode_file_name(outcome.index), outcome.payload)
                entries[outcome.index] = _entry(outcome)
                write_manifest(folder, config, requested, entries)
                simulated += outcome.simulated_s
                advance(outcome)
    counts: dict[str, int] = {}
    for entry in entries.values():
        counts[entry["status"]] = counts.get(entry["status"], 0) + 1
    return DatasetSummary(
        folder, requested, skipped, len(tasks), counts, simulated,
        time.perf_counter() - start, engine,
    )  # fmt: skip


SubmitAll = Callable[[Simulate, list[EpisodeTask]], Iterator[EpisodeOutcome]]


@contextmanager
def _engine(workers: int | None, scheduler: str | None) -> Iterator[tuple[SubmitAll, str]]:
    """``(submit_all, name)``: ``submit_all(fn, tasks)`` yields the outcomes as they finish."""
    if scheduler is None and workers == 0:
        yield _serial, "serial"
        return
    from distributed import as_completed

    with dask_client(workers, scheduler) as (client, name):

        def submit_all(simulate: Simulate, tasks: list[EpisodeTask]) -> Iterator[EpisodeOutcome]:
            task_of = {
                client.submit(
                    simulate, task, key=f"episode-{task.index}", pure=False, retries=1
                ): task
                for task in tasks
            }
            for future in as_completed(list(task_of)):  # type: ignore[no-untyped-call]
                try:
                    outcome: EpisodeOutcome = future.result()
                except Exception as exc:  # e.g. KilledWorker: the task killed worker after worker
                    task = task_of[future]
                    reason = f"the task failed on the cluster: {type(exc).__name__}: {exc}"
                    outcome = EpisodeOutcome(
                        task.index, task.seed, "error", reason, 0, 0.0, 0.0, b"", "", {}, 0.0
                    )
                future.release()
                yield outcome

        yield submit_all, name


@contextmanager
def _progress(
    show: bool, skipped: int, total: int, course: str
) -> Iterator[Callable[[EpisodeOutcome], None]]:
    """A rich progress bar over the episodes (on stderr); ``advance(outcome)`` counts one."""
    faults = 0
    with job_progress(f"episodes of {course}", total, skipped, show, status="0 faulted") as step:

        def advance(outcome: EpisodeOutcome) -> None:
            nonlocal faults
            faults += outcome.status != "ok"
            step(f"{faults} faulted")

        yield advance
