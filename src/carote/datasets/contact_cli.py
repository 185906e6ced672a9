"""The ``carote contact`` command group: labelled residual datasets of the tracked vehicle.

Commands:
    carote contact dataset --course C --episodes N --seed S --out D [--workers K] [--scheduler A]
    carote contact dataset --preset default --out D [--workers K]    one folder per course
    carote contact show EPISODE --out D       residuals with contact shaded, and an image strip

:func:`add_contact_commands` adds the group to the ``carote`` parser; heavy imports (Dask, MuJoCo,
matplotlib) wait until a command runs. Bad input raises :class:`~carote.errors.CaroteError`, which
``carote``'s entry point prints as one ``carote: error: ...`` line (exit code 2).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["add_contact_commands"]


def _summary_json(summary: Any) -> dict[str, Any]:
    return {
        "folder": str(summary.folder),
        "engine": summary.engine,
        "episodes": summary.requested,
        "skipped": summary.skipped,
        "ran": summary.ran,
        "counts": summary.counts,
        "simulated_s": summary.simulated_s,
        "wall_s": round(summary.wall_s, 3),
        "real_time_factor": round(summary.real_time_factor, 3) if summary.ran else None,
    }


def _summary_line(summary: Any) -> str:
    counts = ", ".join(f"{n} {status}" for status, n in summary.counts.items())
    return (
        f"{summary.folder}: {summary.requested} episodes ({counts}); ran {summary.ran}, "
        f"skipped {summary.skipped} already finished, on {summary.engine}, "
        f"{summary.wall_s:.1f} s wall"
    )


def _cmd_dataset(args: argparse.Namespace) -> int:
    from rich.console import Console

    from carote.datasets.episode_task import ObserverSettings
    from carote.datasets.generate import generate_dataset
    from carote.datasets.presets import dataset_preset, generate_collection
    from carote.errors import ConfigurationError
    from carote.terrain.course import load_course

    observer = ObserverSettings(args.gain, args.observer)
    if args.preset is not None:
        given = [flag for flag, value in (("--course", args.course), ("--episodes",
                 args.episodes), ("--duration", args.duration)) if value is not None]  # fmt: skip
        if given:
            raise ConfigurationError(
                f"--preset sets the courses, episodes and durations; drop {', '.join(given)}"
            )
        summaries = generate_collection(
            dataset_preset(args.preset),
            args.out,
            args.seed,
            workers=args.workers,
            scheduler=args.scheduler,
            observer=observer,
            progress=not args.quiet,
        )
    else:
        missing = [flag for flag, value in (("--course", args.course), ("--episodes",
                   args.episodes)) if value is None]  # fmt: skip
        if missing:
            raise ConfigurationError(
                f"give {' and '.join(missing)} (or --preset NAME for a collection of courses)"
            )
        summaries = [
            generate_dataset(
                load_course(args.course),
                args.episodes,
                args.seed,
                args.out,
                workers=args.workers,
                scheduler=args.scheduler,
                duration_s=args.duration,
                observer=observer,
                progress=not args.quiet,
            )
        ]
    if args.json:
        documents = [_summary_json(summary) for summary in summaries]
        print(json.dumps(documents if args.preset is not None else documents[0], indent=2))
    else:
        for summary in summaries:
            Console().print(_summary_line(summary))
    return 1 if any(summary.counts.get("error") for summary in summaries) else 0


def _cmd_show(args: argparse.Namespace) -> int:
    from carote.datasets.episode_figure import show_episode

    written = show_episode(args.episode, args.out, frames=args.frames)
    for path in written:
        print(path)
    return 0


def add_contact_commands(sub: Any) -> Any:
    """Add ``contact`` and its commands to the ``carote`` sub-parsers ``sub``.

    Returns:
        The group's own sub-parsers, for more ``contact`` commands.
    """
    contact = sub.add_parser(
        "contact", help="flipper-terrain contact of the tracked vehicle (thesis ch. 4)"
    )
    commands = contact.add_subparsers(dest="contact", required=True, metavar="COMMAND")
    dataset = commands.add_parser(
        "dataset",
        help="drive a course for N episodes on Dask and record residuals and contact labels",
        description="Either --course C --episodes N, or --preset NAME (a collection: one "
        "dataset folder per course under OUT, as the classifier reads them; see "
        "docs/datasets.md). One Parquet file per episode and manifest.json under OUT; an interrupted run "
        "resumes where it stopped (same settings), and the same seed gives bit-identical files "
        "on any number of workers. Faulted episodes (diverged, flipped over) are listed in the "
        "manifest with their reason and get no file.",
    )
    dataset.add_argument("--course", help="shipped course name or a course TOML")
    dataset.add_argument("--episodes", type=int, help="number of episodes N")
    dataset.add_argument(
        "--preset",
        help="build a named collection instead of one course: OUT/<course>/ per course "
        "(default: the classifier's training data, 8 whole-course episodes of each shipped "
        "course; smoke: one 1 s episode each); replaces --course, --episodes and --duration",
    )
    dataset.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    dataset.add_argument("--out", required=True, help="dataset folder")
    dataset.add_argument(
        "--workers",
        type=int,
        help="worker processes of the local Dask cluster (default: one per core; 0: no Dask)",
    )
    dataset.add_argument(
        "--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786"
    )
    dataset.add_argument(
        "--duration", type=float, help="simulated time per episode [s] (default: the course's)"
    )
    dataset.add_argument(
        "--observer",
        choices=("floating_base", "fixed_base"),
        default="floating_base",
        help="observer reading: measured base twist, or the thesis's fixed base (ablation)",
    )
    dataset.add_argument("--gain", type=float, default=50.0, help="observer gain K [1/s]")
    dataset.add_argument("--quiet", action="store_true", help="no progress bar")
    dataset.add_argument("--json", action="store_true", help="print the summary as JSON")
    dataset.set_defaults(func=_cmd_dataset)
    show = commands.add_parser(
        "show",
        help="plot an episode's residuals with contact shaded, and an image strip of the drive",
        description="Writes EPISODE_residuals.png and EPISODE_strip.png under OUT.",
    )
    show.add_argument("episode", help="an episode file (.parquet) of a dataset")
    show.add_argument("--out", required=True, help="output folder")
    show.add_argument("--frames", type=int, default=6, help="images in the strip (default 6)")
    show.set_defaults(func=_cmd_show)
    from carote.contact.model_cli import add_model_commands  # train | evaluate (issue 12)

    add_model_commands(commands)
    return commands
