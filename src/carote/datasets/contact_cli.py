"""The ``carote contact`` command group: labelled residual datasets of the tracked vehicle.

Commands:
    carote contact dataset --course C --episodes N --seed S --out D [--workers K] [--scheduler A]
    carote contact dataset --preset default --out D [--workers K]    one folder per course
    carote contact show EPISODE --out D       residuals with contact shaded, and an image strip
    carote contact identify --out D [--duration S] [--seed N] [--noise none|default|high]
                                              the flipper dynamics from a simulated experiment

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

    observer = ObserverSettings.with_model(args.gain, args.observer, args.observer_model)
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


def _cmd_identify(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rich.console import Console

    from carote.atomic_files import write_atomic
    from carote.errors import ConfigurationError, OutputError
    from carote.vehicles.identification import identify_flipper_dynamics
    from carote.vehicles.identified_vehicle_model import check_completion

    duration = args.duration
    if not (isinstance(duration, float) and 5.0 <= duration <= 600.0):
        raise ConfigurationError(f"--duration must lie in [5, 600] s, got {duration!r}")
    if args.seed < 0:
        raise ConfigurationError(f"--seed must be an integer >= 0, got {args.seed}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r} exists and is not a folder")
    blocking = next((parent for parent in out.parents if parent.exists()), None)
    if blocking is not None and not blocking.is_dir():
        raise OutputError(f"--out {str(out)!r} lies inside {str(blocking)!r}, which is a file")
    check_completion(args.completion)  # cvxpy for the consistent one, before the simulation
    identification = identify_flipper_dynamics(
        duration_s=duration,
        seed=args.seed,
        noise=args.noise,
        prior=args.prior,
        completion=args.completion,
        validation_s=min(20.0, max(5.0, duration / 2.0)),
    )
    out.mkdir(parents=True, exist_ok=True)
    model_path = out / "vehicle_model.json"
    identification.model.save(model_path)
    summary = {"model_file": str(model_path), **identification.summary()}
    write_atomic(out / "identification.json", json.dumps(summary, indent=2).encode())
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        rms = ", ".join(f"{value:.3f}" for value in summary["validation_rms_nm"])
        Console().print(
            f"{model_path}: {summary['base_parameter_count']} base parameters, cond "
            f"{summary['condition_number']:.3g}, held-out torque RMS per flipper [N m] {rms} "
            f"(prior: {', '.join(f'{v:.3f}' for v in summary['prior_validation_rms_nm'])})"
        )
    return 0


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
    dataset.add_argument(
        "--observer-model",
        default="nominal",
        metavar="MODEL",
        help="the observer's model: nominal (default), cad_error (flipper links +30 %% mass, "
        "CoM 2 cm out; docs/vehicle_identification.md) or the vehicle_model.json of "
        "'carote contact identify'; the manifest records which",
    )
    dataset.add_argument("--quiet", action="store_true", help="no progress bar")
    dataset.add_argument("--json", action="store_true", help="print the summary as JSON")
    dataset.set_defaults(func=_cmd_dataset)
    identify = commands.add_parser(
        "identify",
        help="identify the flipper dynamics from a simulated experiment; write the model file",
        description="The vehicle stands on its tracks on flat ground while the four flippers "
        "follow Fourier trajectories clear of the terrain (docs/vehicle_identification.md). "
        "Writes OUT/vehicle_model.json (for 'carote contact dataset --observer-model') and "
        "OUT/identification.json (condition number, parameter errors against the MJCF truth, "
        "held-out torque RMS per flipper on a second trajectory of half the duration, 5 to 20 s).",
    )
    identify.add_argument("--out", required=True, help="output folder")
    identify.add_argument(
        "--duration", type=float, default=40.0, help="simulated experiment time [s] (40)"
    )
    identify.add_argument("--seed", type=int, default=0, help="excitation and noise seed (0)")
    identify.add_argument(
        "--noise", default="default", help="sensor quality: none, default or high (default)"
    )
    identify.add_argument(
        "--prior",
        default="nominal",
        help="the model the identification completes, the user's CAD model: nominal (default) "
        "or cad_error",
    )
    identify.add_argument(
        "--completion",
        default="consistent",
        help="consistent: the nearest physically consistent parameters (SDP, default); "
        "nearest: the nearest at all",
    )
    identify.add_argument("--json", action="store_true", help="print the summary as JSON")
    identify.set_defaults(func=_cmd_identify)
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
