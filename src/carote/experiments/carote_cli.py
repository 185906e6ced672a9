"""``carote experiment carote``: the command line of :mod:`carote.experiments.carote_loop`."""

from __future__ import annotations

import argparse
import json
from typing import Any

from carote.errors import CaroteError

__all__ = ["add_carote_experiment"]

#: Obstacle-free chapter-3 scenarios a battery checks for false reactions.
FREE_SCENARIOS = ("fig3.3", "fig3.5", "fig3.7", "fig3.9a")


def _run(args: argparse.Namespace) -> int:
    from carote.experiments.carote_loop import run_carote, run_carote_battery
    from carote.experiments.orbit import builtin_scenario, scenario_from_file
    from carote.experiments.outputs import prepare_output_folder

    given = [args.scenario is not None, args.scenario_file is not None, args.random is not None]
    if sum(given) != 1:
        raise CaroteError("give exactly one of --scenario NAME, --scenario-file FILE or --random N")
    if args.random is not None and not 1 <= args.random <= 10000:
        raise CaroteError(f"--random must lie in [1, 10000], got {args.random}")
    if args.seed < 0:
        raise CaroteError(f"--seed must be >= 0, got {args.seed}")
    if args.record is not None and args.random is not None:
        raise CaroteError("--record records one scenario's runs; it cannot be given with --random")
    if args.record is not None:
        import importlib.util

        if importlib.util.find_spec("rosbags") is None:
            raise CaroteError(
                "carote experiment carote --record needs the optional extra 'record' (module "
                "'rosbags' is missing): pip install 'carote[record]'"
            )
    prepare_output_folder(args.out)
    summary: dict[str, Any]
    if args.random is not None:
        summary = run_carote_battery(
            args.random, args.seed, args.out, progress=not args.json, free=FREE_SCENARIOS
        )
    else:
        scenario = (
            builtin_scenario(args.scenario)
            if args.scenario is not None
            else scenario_from_file(args.scenario_file)
        )
        summary = run_carote(scenario, args.out, record=args.record)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(json.dumps(summary.get("targets_met", {}), indent=2))
    return 0


def add_carote_experiment(experiments: argparse._SubParsersAction[Any]) -> None:
    """Register ``carote experiment carote`` on the ``experiment`` sub-command parsers."""
    parser = experiments.add_parser(
        "carote",
        help="issue 15: the contact-aware loop against unaware and oracle runs (unseen obstacles)",
        description="Runs each scenario unaware, contact-aware and oracle; writes summary.json, "
        "timeseries.npz and carote.png under OUT/carote_NAME/ (a battery: "
        "OUT/carote_random_SEED_N/summary.json).",
    )
    parser.add_argument(
        "--scenario", help="built-in scenario (unseen-pillar, unseen-bar, unseen-box)"
    )
    parser.add_argument("--scenario-file", help="scenario file (TOML) with [[unseen_obstacles]]")
    parser.add_argument("--random", type=int, help="a battery of N random scenarios")
    parser.add_argument("--seed", type=int, default=0, help="first seed of the battery")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--record",
        metavar="DIR",
        help="also write a rosbag2 recording (MCAP) of each run to DIR/unaware, DIR/aware and "
        "DIR/oracle, with /contact/state in the aware one (extra 'record'; docs/console.md)",
    )
    parser.set_defaults(func=_run)
