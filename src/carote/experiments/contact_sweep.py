"""Algorithm 1's sweep over (N, h) on a dataset: one Dask task per cell, resumable (issue 12).

``run_sweep`` loads the episodes once, cuts the windows of every N
(:func:`carote.contact.dataset_windows.episode_window_set`), draws the thesis's and the honest
split once per N (:func:`carote.contact.sweep.cell_splits`), and runs each (N, h) cell
(:func:`carote.contact.sweep.run_cell`) as a task:

- ``workers=0``: in this process, cell after cell (tests, debugging);
- ``scheduler=None`` (default): a ``dask.distributed.LocalCluster`` of ``workers`` processes on
  the loopback interface, one thread each (default: one per CPU core);
- ``scheduler="tcp://host:8786"``: an existing cluster (its workers need carote installed).

Each finished cell is written at once to ``OUT/contact/sweep/cells/N{N}_h{h}.json`` (atomically),
keyed by a hash of everything it depends on (episodes, window settings, grid, budget, held-out
courses); a rerun keeps the cells whose key matches and computes only the others. Ctrl-C stops
the sweep: the cells already written stay, the summary says ``"interrupted": true``, and the next
run resumes.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from carote.contact.dataset_windows import WindowSet, concatenate_window_sets, episode_window_set
from carote.contact.protocols import ProtocolSplit, choose_test_courses
from carote.contact.sweep import SweepBudget, SweepGrid, cell_splits, restrict, run_cell
from carote.dask_cluster import dask_client
from carote.datasets.episodes import DatasetEpisode, dataset_episodes
from carote.errors import ConfigurationError
from carote.experiments._io import read_json, write_json
from carote.job_progress import job_progress

__all__ = [
    "EXPONENTS",
    "HEIGHTS",
    "SweepData",
    "SweepOutcome",
    "WindowSettings",
    "load_sweep_data",
    "run_sweep",
    "sweep_folder",
    "sweep_key",
]

#: Table 4.1's N and h ranges.
EXPONENTS = (5, 6, 7, 8, 9)
HEIGHTS = (3, 4, 5, 6, 7, 8, 9)


@dataclass(frozen=True)
class WindowSettings:
    """How windows are cut (the thesis states none of these).

    Attributes:
        hop_fraction: Hop between windows as a fraction of L (0.25: L/4).
        decimation: Decimation factor from the 1 kHz recording rate.
        threshold: Label threshold on the mean contact tag.
    """

    hop_fraction: float = 0.25
    decimation: int = 1
    threshold: float = 0.5


@dataclass(frozen=True)
class SweepData:
    """The windows of every N and their splits.

    Attributes:
        episodes: The dataset's episodes.
        test_courses: The held-out courses of the honest protocol.
        windows: Per N, the windows some split uses.
        splits: Per N, the (thesis, honest) splits into ``windows[N]``.
        totals: Per N, (windows cut, contact prior) before any draw.
    """

    episodes: tuple[DatasetEpisode, ...]
    test_courses: tuple[str, ...]
    windows: dict[int, WindowSet]
    splits: dict[int, tuple[ProtocolSplit, ...]]
    totals: dict[int, tuple[int, float]]


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep left on disk.

    Attributes:
        cells: Every finished cell's result (this run's and earlier runs' kept ones).
        computed: Cells computed by this run.
        kept: Cells kept from an earlier run.
        interrupted: Stopped by Ctrl-C before every cell finished.
        elapsed_s: Wall time of this run [s].
        engine: ``"serial"``, ``"local:K"`` or the scheduler's address.
        summary_path: ``OUT/contact/sweep/summary.json``.
    """

    cells: tuple[dict[str, Any], ...]
    computed: int
    kept: int
    interrupted: bool
    elapsed_s: float
    engine: str
    summary_path: Path


def sweep_folder(out: str | Path) -> Path:
    """``OUT/contact/sweep``."""
    return Path(out) / "contact" / "sweep"


def load_sweep_data(
    data: Sequence[str | Path],
    exponents: Sequence[int],
    settings: WindowSettings,
    grid: SweepGrid,
    budget: SweepBudget,
    test_courses: Sequence[str] | None = None,
) -> SweepData:
    """Read the episodes, cut the windows of each N and draw the splits.

    Raises:
        DatasetError: A folder is not a dataset.
        ConfigurationError: No finished episode, or fewer than 2 courses.
    """
    episodes = tuple(dataset_episodes(data))
    if not episodes:
        raise ConfigurationError(f"no finished episode in {', '.join(map(str, data))}")
    courses = sorted({e.course for e in episodes})
    if len(courses) < 2:
        raise ConfigurationError(
            f"the honest protocol holds out course types and needs at least 2; the data has {courses}"
        )
    held = (
        tuple(sorted(test_courses))
        if test_courses
        else choose_test_courses(courses, 0.3, budget.seed)
    )
    records = [(e, e.load()) for e in episodes]
    windows: dict[int, WindowSet] = {}
    splits: dict[int, tuple[ProtocolSplit, ...]] = {}
    totals: dict[int, tuple[int, float]] = {}
    for exponent in exponents:
        hop = max(1, round(settings.hop_fraction * 2**exponent))
        every = concatenate_window_sets(
            episode_window_set(
                record,
                exponent,
                group=episode.group,
                course=episode.course,
                hop=hop,
                decimation=settings.decimation,
                threshold=settings.threshold,
            )
            for episode, record in records
        )
        totals[exponent] = (every.size, every.prior)
        windows[exponent], splits[exponent] = restrict(
            every, cell_splits(every, held, grid, budget)
        )
    return SweepData(episodes, held, windows, splits, totals)


def _key(data: SweepData, settings: WindowSettings, grid: SweepGrid, budget: SweepBudget) -> str:
    text = json.dumps(
        {
            "episodes": [[e.course, e.group, e.seed, str(e.path.resolve())] for e in data.episodes],
            "test_courses": list(data.test_courses),
            "settings": asdict(settings),
            "grid": asdict(grid),
            "budget": asdict(budget),
            "version": 1,
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _cell_path(folder: Path, exponent: int, height: int) -> Path:
    return folder / "cells" / f"N{exponent}_h{height}.json"


def _task(
    windows: WindowSet,
    height: int,
    grid: SweepGrid,
    budget: SweepBudget,
    splits: tuple[ProtocolSplit, ...],
) -> dict[str, Any]:
    try:  # one BLAS thread per task: the cluster runs one task per core
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

        with threadpool_limits(1):
            return run_cell(windows, height, grid, budget, splits)
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return run_cell(windows, height, grid, budget, splits)


Submit = Callable[[SweepData, list[tuple[int, int]]], Iterator[dict[str, Any]]]


@contextmanager
def _engine(
    workers: int | None, scheduler: str | None, grid: SweepGrid, budget: SweepBudget
) -> Iterator[tuple[Submit, str]]:
    if scheduler is None and workers == 0:

        def serial(data: SweepData, cells: list[tuple[int, int]]) -> Iterator[dict[str, Any]]:
            for exponent, height in cells:
                yield _task(data.windows[exponent], height, grid, budget, data.splits[exponent])

        yield serial, "serial"
        return
    from distributed import as_completed

    with dask_client(workers, scheduler) as (client, name):

        def submit(data: SweepData, cells: list[tuple[int, int]]) -> Iterator[dict[str, Any]]:
            shared = {
                n: client.scatter(data.windows[n], broadcast=False)
                for n in sorted({n for n, _ in cells})
            }
            # Larger cells first (more features), so the last tasks are short ones.
            ordered = sorted(cells, key=lambda c: -(2 ** c[1]) * c[0])
            futures = [
                client.submit(
                    _task,
                    shared[n],
                    h,
                    grid,
                    budget,
                    data.splits[n],
                    key=f"contact-N{n}-h{h}",
                    pure=False,
                )
                for n, h in ordered
            ]
            for future in as_completed(futures):  # type: ignore[no-untyped-call]
                result: dict[str, Any] = future.result()
                future.release()
                yield result

        yield submit, name


def sweep_key(
    data: SweepData, settings: WindowSettings, grid: SweepGrid, budget: SweepBudget
) -> str:
    """The hash that a finished cell must carry to be kept by a rerun."""
    return _key(data, settings, grid, budget)


def run_sweep(
    sweep: SweepData,
    out: str | Path,
    *,
    grid: SweepGrid,
    budget: SweepBudget,
    settings: WindowSettings = WindowSettings(),
    heights: Sequence[int] = HEIGHTS,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> SweepOutcome:
    """Run (or resume) the sweep over the N of ``sweep`` x ``heights`` (module docstring).

    Args:
        sweep: The windows and splits (:func:`load_sweep_data`, with the same ``grid``,
            ``budget`` and ``settings``).
        out: Output folder.
        grid: Hyperparameter grid.
        budget: Subsampling and FGM budget.
        settings: Window settings (for the cells' key).
        heights: Tree heights h.
        workers: Local Dask workers (0: serial in this process; None: one per core).
        scheduler: Address of an existing Dask scheduler.
        progress: Show a rich progress bar on stderr.

    Returns:
        The outcome; the summary is written to ``OUT/contact/sweep/summary.json``.
    """
    start = time.perf_counter()
    folder = sweep_folder(out)
    exponents = sorted(sweep.windows)
    key = _key(sweep, settings, grid, budget)
    cells: dict[tuple[int, int], dict[str, Any]] = {}
    todo: list[tuple[int, int]] = []
    for exponent in exponents:
        for height in heights:
            kept = read_json(_cell_path(folder, exponent, height))
            if isinstance(kept, dict) and kept.get("key") == key:
                cells[(exponent, height)] = kept
            else:
                todo.append((exponent, height))
    kept_count = len(cells)
    interrupted = False
    engine = "none"
    if todo:
        try:
            with (
                _engine(workers, scheduler, grid, budget) as (submit, engine),
                job_progress(
                    "contact sweep (N, h) cells", kept_count + len(todo), kept_count, progress
                ) as advance,
            ):
                for result in submit(sweep, todo):
                    n, h = int(result["N"]), int(result["h"])
                    total, prior = sweep.totals[n]
                    result.update(key=key, windows_total=total, prior_total=prior)
                    write_json(_cell_path(folder, n, h), result)
                    cells[(n, h)] = result
                    advance(f"N={n} h={h} {result['cell_s']:.0f} s")
        except KeyboardInterrupt:
            interrupted = True
    ordered = tuple(cells[c] for c in sorted(cells))
    elapsed = time.perf_counter() - start
    summary = {
        "key": key,
        "episodes": len(sweep.episodes),
        "courses": sorted({e.course for e in sweep.episodes}),
        "test_courses": list(sweep.test_courses),
        "windows": {str(n): {"total": t, "prior": p} for n, (t, p) in sweep.totals.items()},
        "grid": asdict(grid),
        "budget": asdict(budget),
        "settings": asdict(settings),
        "engine": engine,
        "cells_done": len(ordered),
        "cells_total": len(exponents) * len(heights),
        "computed": len(cells) - kept_count,
        "kept": kept_count,
        "interrupted": interrupted,
        "elapsed_s": elapsed,
        "cells_cpu_s": sum(float(c.get("cell_cpu_s", 0.0)) for c in ordered),
    }
    summary_path = folder / "summary.json"
    write_json(summary_path, summary)
    return SweepOutcome(
        ordered, len(cells) - kept_count, kept_count, interrupted, elapsed, engine, summary_path
    )
