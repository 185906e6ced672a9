"""``carote contact train`` and ``carote contact evaluate``: the shipped contact model's commands.

Commands:
    carote contact train --data DIR... --out MODEL.npz [--seed S] [--json] [--quiet]
    carote contact evaluate [--model MODEL.npz] --data DIR... [--json] [--quiet]

``--data`` takes dataset folders or collections of them (:func:`carote.datasets.dataset_episodes`).
:func:`add_model_commands` adds both to the ``contact`` group's sub-parsers; the heavy imports wait
until a command runs. Inputs are checked before any work: a missing folder, a folder that is no
dataset, an unreadable model file or an out-of-range setting raises a
:class:`~carote.errors.CaroteError` naming it, which ``carote`` prints as one line (exit 2).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from carote.errors import CaroteError

__all__ = ["add_model_commands"]


def _episodes(paths: list[str]) -> Any:
    from carote.datasets.episodes import dataset_episodes

    episodes = dataset_episodes(paths)
    if not episodes:
        raise CaroteError(
            f"--data {' '.join(paths)}: no finished episodes (every manifest entry failed or the "
            "datasets are empty)"
        )
    return episodes


def _figures_line(summary: dict[str, Any]) -> str:
    def show(key: str, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{value * scale:.{digits}f}{unit}"

    return (
        f"accuracy {show('accuracy')}, balanced accuracy {show('balanced_accuracy')}, "
        f"F1 {show('f1')}, ROC-AUC {show('roc_auc')}, prior {show('prior')} "
        f"({summary['windows']} windows); latency median {show('latency_median_s', ' ms', 1e3, 0)}"
        f", p95 {show('latency_p95_s', ' ms', 1e3, 0)}; missed {summary['missed_contacts']} of "
        f"{summary['contacts']} contacts; {show('false_alarms_per_min', digits=2)} false alarms "
        "per flipper-minute"
    )


def _cmd_train(args: argparse.Namespace) -> int:
    from carote.contact.model_file import save_model
    from carote.contact.training import TrainingSettings, train_contact_model

    out = Path(args.out)
    if out.suffix != ".npz":
        raise CaroteError(f"--out {out}: a model file name must end in .npz")
    if out.is_dir():
        raise CaroteError(f"--out {out}: is a folder; name a model file (.npz)")
    if out.parent.exists() and not out.parent.is_dir():
        raise CaroteError(f"--out {out}: {out.parent} is not a folder")
    overrides = _setting_overrides(args)
    try:
        settings = TrainingSettings(**overrides)
        settings.features()  # --extra without its module
    except CaroteError as exc:
        name = str(exc).split(" ", 1)[0]
        option = f"--{name.replace('_', '-')}" if name in overrides else "training settings"
        raise CaroteError(f"{option}: {exc}") from exc
    episodes = _episodes(args.data)
    result = train_contact_model(episodes, settings, seed=args.seed, progress=not args.quiet)
    save_model(result.model, out)
    summary = {
        "model": str(out),
        "seed": args.seed,
        "train_episodes": len(result.train_episodes),
        "test_episodes": len(result.test_episodes),
        "training_windows": result.windows,
        "training_prior": round(result.prior, 6),
        "selected_features": result.selected_features,
        "active_subsets": result.active_subsets,
        "support_vectors": result.support_vectors,
        "fit_s": round(result.fit_s, 2),
        "evaluate_s": round(result.evaluate_s, 2),
        "held_out": None if result.held_out is None else result.held_out.summary(),
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"{out}: {result.selected_features} features selected ({result.active_subsets} FGM "
        f"subsets), {result.support_vectors} support vectors, from {result.windows} windows of "
        f"{len(result.train_episodes)} episodes in {result.fit_s:.1f} s"
    )
    if result.held_out is None:
        print("held out: no episodes (every course has a single episode)")
    else:
        held = summary["held_out"]
        print(f"held out ({len(result.test_episodes)} episodes, online): {_figures_line(held)}")
    return 0


def _setting_overrides(args: argparse.Namespace) -> dict[str, Any]:
    names = ("exponent", "height", "decimation", "max_windows")
    overrides = {name: getattr(args, name) for name in names if getattr(args, name) is not None}
    if args.extra:
        overrides["extra"] = True
    return overrides


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from carote.contact.evaluation import evaluate_model
    from carote.contact.model_file import default_model_path, load_model
    from carote.contact.training import episode_key

    path = Path(args.model) if args.model else default_model_path()
    model = load_model(path)
    episodes = _episodes(args.data)
    evaluation = evaluate_model(model, episodes, progress=not args.quiet)
    summary = {"model": str(path), **evaluation.summary()}
    trained_on = set(model.training.get("train_episodes", []))
    summary["episodes_in_training_set"] = sum(episode_key(e) in trained_on for e in episodes)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{path} on {evaluation.episodes} episodes (online): {_figures_line(summary)}")
    if summary["episodes_in_training_set"]:
        print(
            f"note: {summary['episodes_in_training_set']} of these episodes trained the model "
            "(same course and seed): the figures are optimistic"
        )
    return 0


def add_model_commands(commands: Any) -> None:
    """Add ``train`` and ``evaluate`` to the ``contact`` group's sub-parsers ``commands``."""
    train = commands.add_parser(
        "train",
        help="train the contact model (WPD + FGM + RBF SVM) on dataset folders",
        description="Splits each course's episodes (grouped by episode, 30 %% held out), trains "
        "on windows of the block-averaged residual (N=6, h=3, q=2 by default) and prints the "
        "online detector's figures on the held-out episodes. The same data and seed give the "
        "same model file.",
    )
    train.add_argument(
        "--data", nargs="+", required=True, metavar="DIR", help="dataset folders or collections"
    )
    train.add_argument("--out", required=True, metavar="MODEL", help="model file to write (.npz)")
    train.add_argument("--seed", type=int, default=0, help="split and window-draw seed (0)")
    train.add_argument("--exponent", type=int, help="window exponent N, L = 2^N (default 6)")
    train.add_argument("--height", type=int, help="wavelet-packet height h (default 3)")
    train.add_argument("--decimation", type=int, help="block-mean decimation q (default 2)")
    train.add_argument("--max-windows", type=int, help="cap on training windows (2000)")
    train.add_argument(
        "--extra",
        action="store_true",
        help="add the terrain signals' features (flipper angle and rate, base roll and pitch "
        "rates, track speed; needs carote.contact.extra_features)",
    )
    train.add_argument("--json", action="store_true", help="print the summary as JSON")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(func=_cmd_train)
    evaluate = commands.add_parser(
        "evaluate",
        help="run a contact model's online detector over dataset episodes and score it",
        description="Window scores (accuracy, balanced accuracy, F1, ROC-AUC, prior) and event "
        "scores (detection latency from onset, missed contacts, false alarms per flipper-minute) "
        "of the detector fed one sample per call. Without --model: the shipped model.",
    )
    evaluate.add_argument("--model", metavar="MODEL", help="model file (default: the shipped one)")
    evaluate.add_argument(
        "--data", nargs="+", required=True, metavar="DIR", help="dataset folders or collections"
    )
    evaluate.add_argument("--json", action="store_true", help="print the figures as JSON")
    evaluate.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluate.set_defaults(func=_cmd_evaluate)
