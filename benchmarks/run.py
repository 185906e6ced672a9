"""Run every ``bench_*.py`` module of this folder and print a table of per-call times.

Each module exposes ``CASES``: a list of :class:`Case` (name, zero-argument callable and, optionally,
the name of a peer case measured in the same run, against which a ratio is printed). Each case is
calibrated to about 20 ms per repeat and repeated; the table gives median, min and max per call.

Usage: ``python benchmarks/run.py [--repeats N] [--filter TEXT] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
import timeit
from pathlib import Path

from rich.console import Console
from rich.table import Table

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from harness import Case  # noqa: E402


def _load_cases() -> list[Case]:
    cases: list[Case] = []
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot load benchmark module {path}")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        cases.extend(module.CASES)
    return cases


def _measure(case: Case, repeats: int) -> list[float]:
    timer = timeit.Timer(case.function)
    number, elapsed = timer.autorange()  # at least 0.2 s in total
    number = max(1, int(number * 0.02 / max(elapsed, 1e-9) * 10) // 10 or 1)
    return [t / number for t in timer.repeat(repeat=repeats, number=number)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=31)
    parser.add_argument("--filter", default="")
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    args = parser.parse_args()
    cases = [c for c in _load_cases() if args.filter in c.name]
    results: dict[str, dict[str, float]] = {}
    for case in cases:
        samples = _measure(case, args.repeats)
        results[case.name] = {
            "median_us": statistics.median(samples) * 1e6,
            "min_us": min(samples) * 1e6,
            "max_us": max(samples) * 1e6,
        }
    table = Table(title=f"CAROTE benchmarks (per call, {args.repeats} repeats)")
    for column in ("case", "median us", "min us", "max us", "target us", "vs peer"):
        table.add_column(column, justify="left" if column == "case" else "right")
    for case in cases:
        row = results[case.name]
        ratio = ""
        if case.peer and case.peer in results:
            factor = results[case.peer]["median_us"] / row["median_us"]
            row["speedup_vs_peer"] = factor
            ratio = f"{factor:.1f}x faster than {case.peer}"
        target = ""
        if case.target_us is not None:
            verdict = "ok" if row["median_us"] <= case.target_us else "MISSED"
            target = f"<= {case.target_us:g} ({verdict})"
        table.add_row(
            case.name,
            f"{row['median_us']:.2f}",
            f"{row['min_us']:.2f}",
            f"{row['max_us']:.2f}",
            target,
            ratio,
        )
    console = Console(width=160)
    console.print(table)
    for case in cases:
        if case.note is not None:
            console.print(f"{case.name}: {case.note()}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
