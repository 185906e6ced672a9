"""``carote experiment contact``: its arguments (light: nothing of the contact extra imported)."""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["add_contact_experiment"]

TABLE_CHOICES = ("4.1", "4.2", "4.3", "baselines")
FIGURE_CHOICES = ("4.3", "4.4", "4.5", "4.6")


def _cell(text: str) -> tuple[int, int]:
    try:
        n, h = (int(part) for part in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected N,h (e.g. 8,5), got {text!r}") from exc
    return n, h


def _cmd_experiment_contact(args: argparse.Namespace) -> int:
    from carote.contact.sweep import SweepBudget
    from carote.experiments.contact import ContactRun, run_contact_experiment
    from carote.experiments.contact_sweep import WindowSettings

    tables = [t for group in args.table or [] for t in group]
    figures = [f for group in args.figure or [] for f in group]
    if not tables and not figures:
        args.parser.error("give at least one --table or --figure")
    run = None
    if args.data:
        run = ContactRun(
            data=tuple(args.data),
            full=args.full,
            budget=SweepBudget(
                max_train=args.max_train,
                max_test=args.max_test,
                fgm_max_iterations=args.fgm_iterations,
                seed=args.seed,
            ),
            settings=WindowSettings(decimation=args.decimation, threshold=args.label_threshold),
            exponents=tuple(args.exponents),
            heights=tuple(args.heights),
            test_courses=tuple(args.test_courses) if args.test_courses else None,
            baseline_cell=args.baseline_cell,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.json,
        )
    summary = run_contact_experiment(tables, figures, args.out, run)
    if args.json:  # Table 4.1 alone prints its own summary, as before the sweep existed
        alone = tables == ["4.1"] and not figures
        print(json.dumps(summary["tables"]["4.1"] if alone else summary, indent=2, default=str))
        return 130 if summary.get("interrupted") else 0
    for table, info in summary["tables"].items():
        if table == "4.1":
            print(
                f"table 4.1: {info['matched']} of {info['rows']} rows match the thesis; written "
                f"to {info['markdown']} and {info['json']}"
            )
        else:
            print(f"table {table}: {info['markdown']}")
    for figure, paths in summary.get("figures", {}).items():
        print(f"figure {figure}: {', '.join(paths)}")
    headline = summary.get("headline")
    if headline:
        best = headline["thesis_best"]
        honest = headline["honest_best"]
        print(
            f"thesis protocol: best test accuracy {best['test_accuracy_pct']:.2f} % at N = "
            f"{best['N']}, h = {best['h']} (prior {best['test_prior_pct']:.1f} %, majority "
            f"{best['majority_pct']:.1f} %; thesis 84.31 %)"
        )
        print(
            f"honest protocol: held-out courses balanced accuracy "
            f"{honest['heldout_balanced_accuracy_pct']:.2f} % at N = {honest['N']}, h = "
            f"{honest['h']} (chosen on the grouped folds; target 90 %)"
        )
    if summary.get("interrupted"):
        print("interrupted: the finished cells are kept; rerun the same command to resume")
        return 130
    return 0


def add_contact_experiment(experiments: argparse._SubParsersAction[Any]) -> None:
    """Register ``carote experiment contact`` on the ``experiment`` sub-command parsers."""
    contact = experiments.add_parser(
        "contact",
        help="chapter 4: flipper-contact tables 4.1-4.3, baselines, figures 4.3-4.6",
        description="Table 4.1 needs no data. Tables 4.2, 4.3, 'baselines' and the figures run "
        "Algorithm 1's sweep over N = 5..9, h = 3..9 on --data (one Dask task per (N, h) cell, "
        "resumable: finished cells are kept under OUT/contact/sweep/cells; Ctrl-C keeps them) "
        "under two protocols: the thesis's (random window split, model kept on the test split) "
        "and an honest one (split by episode, choice on the validation folds, a second test on "
        "held-out courses). Writes OUT/contact/table*.{json,md}, fig*.png and summary.json.",
    )
    contact.add_argument(
        "--table", nargs="+", action="append", choices=TABLE_CHOICES, help="tables to write"
    )
    contact.add_argument(
        "--figure", nargs="+", action="append", choices=FIGURE_CHOICES, help="figures to draw"
    )
    contact.add_argument("--data", nargs="+", metavar="DIR", help="dataset folders or collections")
    contact.add_argument("--out", required=True, help="output folder")
    contact.add_argument(
        "--full", action="store_true", help="the thesis's full grid (default: exponent step 2)"
    )
    contact.add_argument("--scheduler", metavar="ADDR", help="an existing Dask scheduler")
    contact.add_argument(
        "--workers", type=int, help="local Dask workers (0: serial in this process; default: cores)"
    )
    contact.add_argument(
        "--max-train", type=int, default=240, help="training windows drawn per cell and split"
    )
    contact.add_argument(
        "--max-test", type=int, default=1500, help="test windows drawn per cell and test set"
    )
    contact.add_argument(
        "--fgm-iterations", type=int, default=6, help="FGM cutting-plane iterations (subsets)"
    )
    contact.add_argument(
        "--decimation", type=int, default=1, help="decimation of the 1 kHz signals"
    )
    contact.add_argument(
        "--label-threshold", type=float, default=0.5, help="window label threshold on mean tag"
    )
    contact.add_argument("--test-courses", nargs="+", metavar="COURSE", help="held-out courses")
    contact.add_argument(
        "--baseline-cell", type=_cell, default=(8, 5), metavar="N,h", help="cell of the baselines"
    )
    contact.add_argument(
        "--exponents", type=int, nargs="+", default=[5, 6, 7, 8, 9], metavar="N", help="N values"
    )
    contact.add_argument(
        "--heights",
        type=int,
        nargs="+",
        default=[3, 4, 5, 6, 7, 8, 9],
        metavar="h",
        help="h values",
    )
    contact.add_argument("--seed", type=int, default=0, help="seed of the splits and draws")
    contact.add_argument("--json", action="store_true", help="print the summary as JSON")
    contact.set_defaults(func=_cmd_experiment_contact, parser=contact)
