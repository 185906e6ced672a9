"""A battery of random orbit scenarios and the acceptance bar of issue 13 (section 4).

:func:`random_orbit_scenario` draws scenario ``index`` of battery ``seed`` from its own
generator (``numpy.random.SeedSequence([seed, index])``, so a scenario does not depend on how
many the battery holds), as the TOML data of a scenario file (docs/scenarios.md):

- **operator**: a held start (longitude 160-200 deg, latitude -15-10 deg, radius 0.45-0.7 m,
  1.5 s), then 2-3 eased moves (1.5-3 s each), the last one held for 2 s. Each move is drawn,
  with odds :data:`WIDE_ODDS`, across the whole command range of the experiment's limits
  (longitude 120-240 deg, latitude -80-80 deg, radius 0.2-1.5 m), where many orbit points are
  beyond the youBot's reach, and otherwise from the chapter-3 working range (longitude
  140-220 deg, latitude -20-15 deg, radius 0.4-0.75 m);
- **target**: x 0.9-1.3 m, y -0.2-0.2 m, z 0.15-0.45 m;
- **obstacles**: 0-3, each a sphere (radius 3-8 cm), a box (half-extents 3-8 cm) or a vertical
  cylinder (radius 3-6 cm, half-height 5-30 cm) centred 12-35 cm off a point of the straight
  line from the arm's shoulder to one of the commanded orbit points; a draw that overlaps the
  robot's start pose (the scenario checks refuse it) is drawn again;
- **disturbances**: localization noise 0-5 mm with an outlier rate 0-2 %, one-way delay
  0-200 ms, jitter 0-20 ms (at most the delay), drops 0-10 %, each way;
- **network**: robot-side or operator-side control with equal odds; operator-side with the
  predictor and the robot's command playout; **filters**: the Kalman target estimator when there is noise.

:func:`run_orbit_battery` writes each scenario as ``DIR/scenarios/<name>.toml`` (re-run one with
``carote experiment orbit --scenario-file``), runs it (:func:`~carote.experiments.orbit.run_orbit`,
outputs under ``DIR/runs/``), appends one JSON line to ``DIR/runs.jsonl`` and rewrites
``DIR/aggregate.json`` atomically after every run. A battery run again in the same folder skips
the scenarios already in ``runs.jsonl``; Ctrl-C stops it after the step under way and keeps
every finished run.

Whether a run's commands are *reachable* is decided by a nominal probe: the same controller,
on a kinematic plant (exact integration of its commands, no servo, noise or delay) with the
obstacles it knows, follows the same scripted course; the course is reachable when the
controller never reports ``unreachable`` and the tip and RCM errors end below 5 mm. For the
others the bar asks the robot to hold still at the end: joint rates over the last second below
:data:`HOLD_RATE_FRACTION` of their limits (RMS).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.atomic_files import write_atomic
from carote.errors import CaroteError, ScenarioError

if TYPE_CHECKING:
    from carote.experiments.orbit import Scenario

__all__ = [
    "BAR",
    "HOLD_RATE_FRACTION",
    "BatteryOptions",
    "aggregate",
    "random_orbit_scenario",
    "reachable_probe",
    "run_orbit_battery",
    "run_orbit_battery_cli",
    "scenario_toml",
]

#: The generator's ranges (see the module docstring).
LONGITUDE_DEG = (120.0, 240.0)
LATITUDE_DEG = (-80.0, 80.0)
RADIUS_M = (0.2, 1.5)
#: The chapter-3 working range of a move, and the odds of a move across the whole range.
WORKING_LONGITUDE_DEG = (140.0, 220.0)
WORKING_LATITUDE_DEG = (-20.0, 15.0)
WORKING_RADIUS_M = (0.4, 0.75)
WIDE_ODDS = 0.25
MOVE_S = (1.5, 3.0)
#: Distance of an obstacle's centre from the line shoulder - orbit point [m].
OBSTACLE_OFFSET_M = (0.12, 0.35)
START_S = 1.5
HOLD_S = 2.0
NOISE_M = (0.0, 0.005)
OUTLIER_RATE = (0.0, 0.02)
DELAY_S = (0.0, 0.2)
JITTER_S = 0.02
DROP_RATE = (0.0, 0.1)
#: Tolerance of the probe's final tip and RCM errors [m] (the manifold's 5 mm).
PROBE_TOLERANCE_M = 0.005
#: Largest RMS joint rate over the last second, relative to the limit, of a robot that holds
#: still at an unreachable command.
HOLD_RATE_FRACTION = 0.02
#: The acceptance bar of issue 13 (section 4), per run.
BAR = {
    "joint_limit_violations": 0,
    "velocity_limit_violations": 0,
    "collisions": 0,
    "nan": 0,
    "chatter_fraction": 0.02,
    "rcm_error_rms_m": 0.005,
    "hold_rate_fraction": HOLD_RATE_FRACTION,
}
#: Largest valid ``--random`` count.
MAX_RUNS = 100000


def _obstacle(
    rng: np.random.Generator,
    shoulder: np.ndarray[Any, Any],
    point: np.ndarray[Any, Any],
    index: int,
) -> dict[str, Any]:
    """One obstacle beside the line from ``shoulder`` to the orbit ``point``."""
    s = float(rng.uniform(0.3, 1.0))
    on_line = shoulder + s * (point - shoulder)
    side = rng.normal(size=3)
    side /= float(np.linalg.norm(side))
    centre = on_line + float(rng.uniform(*OBSTACLE_OFFSET_M)) * side
    centre[2] = max(float(centre[2]), 0.03)
    kind = ("sphere", "box", "cylinder")[int(rng.integers(3))]
    if kind == "sphere":
        size = [float(rng.uniform(0.03, 0.08))]
    elif kind == "box":
        size = [float(v) for v in rng.uniform(0.03, 0.08, size=3)]
    else:
        size = [float(rng.uniform(0.03, 0.06)), float(rng.uniform(0.05, 0.3))]
    return {
        "type": kind,
        "center": [round(float(c), 4) for c in centre],
        "size": [round(v, 4) for v in size],
        "name": f"obstacle{index}",
    }


def _orbit_point(target: list[float], waypoint: list[float]) -> np.ndarray[Any, Any]:
    """The camera position [m] that a waypoint commands (eq. 3.6)."""
    lon, lat, rho = math.radians(waypoint[0]), math.radians(waypoint[1]), waypoint[2]
    direction = np.array(
        [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
    )
    return np.asarray(target, dtype=np.float64) + rho * direction


def random_orbit_scenario(seed: int, index: int, attempts: int = 50) -> dict[str, Any]:
    """The scenario data (a scenario file's tables) of scenario ``index`` of battery ``seed``.

    Args:
        seed: The battery's seed (non-negative).
        index: The scenario's index in the battery (non-negative).
        attempts: Draws of the obstacles before giving up on them.

    Returns:
        The tables, valid against :mod:`carote.experiments.scenario_schema` (checked).

    Raises:
        ScenarioError: No obstacle draw clear of the start pose within ``attempts``.
    """
    from carote.experiments.orbit import scenario_from_data

    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    name = battery_name(seed, index)

    def uniform(bounds: tuple[float, float]) -> float:
        return round(float(rng.uniform(*bounds)), 4)

    start = [uniform((160.0, 200.0)), uniform((-15.0, 10.0)), uniform((0.45, 0.7)), START_S]
    moves = []
    for _ in range(int(rng.integers(2, 4))):
        wide = bool(rng.uniform() < WIDE_ODDS)
        ranges = (
            (LONGITUDE_DEG, LATITUDE_DEG, RADIUS_M)
            if wide
            else (WORKING_LONGITUDE_DEG, WORKING_LATITUDE_DEG, WORKING_RADIUS_M)
        )
        moves.append([*(uniform(bounds) for bounds in ranges), uniform(MOVE_S)])
    waypoints = [start, *moves, [*moves[-1][:3], HOLD_S]]
    target = [uniform((0.9, 1.3)), uniform((-0.2, 0.2)), uniform((0.15, 0.45))]
    delay = uniform(DELAY_S)
    noise = uniform(NOISE_M)
    architecture = ("robot-side", "operator-side")[int(rng.integers(2))]
    network: dict[str, Any] = {"architecture": architecture}
    if architecture == "operator-side":
        # Operator-side control is judged with its delay compensation: the predictor, exact
        # through the robot's command playout. (Earlier versions drew an uncompensated run half
        # of the time; the draw is kept so that the other draws of a seed stay the same.)
        rng.integers(2)
        network["compensation"] = "predictor"
        network["command_playout"] = True
    data: dict[str, Any] = {
        "scenario": {"claim": f"random orbit battery {seed}, scenario {index} (issue 13)"},
        "operator": {"waypoints": waypoints},
        "target": {"position": target},
        "disturbances": {
            "localization_noise_m": noise,
            "outlier_rate": uniform(OUTLIER_RATE),
            "delay_s": delay,
            "jitter_s": round(min(delay, float(rng.uniform(0.0, JITTER_S))), 4),
            "drop_rate": uniform(DROP_RATE),
            "seed": int(rng.integers(0, 2**31)),
        },
        "network": network,
        "filters": {"target": "kalman" if noise > 0.0 else "raw"},
    }
    count = int(rng.integers(0, 4))
    shoulder = np.array([0.14, 0.0, 0.25])  # the arm's base, above the youBot's front
    points = [_orbit_point(target, w) for w in moves]
    for _ in range(attempts):
        obstacles = [
            _obstacle(rng, shoulder, points[int(rng.integers(len(points)))], k)
            for k in range(count)
        ]
        if obstacles:
            data["obstacles"] = obstacles
        try:
            scenario_from_data(data, name, name)
        except ScenarioError:
            continue
        return data
    raise ScenarioError(name, "obstacles", f"no draw clear of the start pose in {attempts}")


def battery_name(seed: int, index: int) -> str:
    """The name (and file stem) of scenario ``index`` of battery ``seed``."""
    return f"random-{seed}-{index:04d}"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"TOML cannot hold {value!r}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML for {type(value).__name__}")


def scenario_toml(data: dict[str, Any], comment: str = "") -> str:
    """The TOML text of scenario ``data`` (tables of scalars and lists; ``obstacles`` an array).

    Args:
        data: Scenario tables, as :func:`random_orbit_scenario` returns them.
        comment: A comment for the file's first lines.
    """
    lines = [f"# {line}" for line in comment.splitlines()]
    for table, content in data.items():
        if isinstance(content, list):
            for entry in content:
                lines += ["", f"[[{table}]]"]
                lines += [f"{key} = {_toml_value(value)}" for key, value in entry.items()]
            continue
        lines += ["", f"[{table}]"]
        for key, value in content.items():
            if key == "waypoints":
                rows = ",\n".join(f"    {_toml_value(row)}" for row in value)
                lines.append(f"{key} = [\n{rows},\n]")
            else:
                lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines).lstrip("\n") + "\n"


def reachable_probe(scenario: Scenario, control_dt: float = 0.01) -> dict[str, Any]:
    """Follow the scenario's course with the controller on a kinematic plant (no disturbance).

    Returns:
        ``reachable`` (never ``unreachable`` and both errors below 5 mm at the end),
        ``probe_tip_error_m``, ``probe_rcm_error_m``, ``probe_unreachable_steps`` and
        ``probe_reasons`` (the reasons the controller gave, sorted).
    """
    from carote.control.link_shapes import link_shapes
    from carote.experiments.orbit import experiment_params, scripted_command
    from carote.experiments.scenario_schema import control_obstacles
    from carote.robots import youbot
    from carote.robots.youbot_description import LINK_SHAPES
    from carote.teleop import OrbitController, orbit_params_from_mapping

    robot = youbot()
    params = orbit_params_from_mapping(scenario.controller, experiment_params())
    obstacles = control_obstacles(scenario.obstacles)
    links = link_shapes(LINK_SHAPES) if obstacles else ()
    controller = OrbitController(robot, params, links=links)
    q = robot.home() if scenario.initial_q is None else np.asarray(scenario.initial_q)
    target = np.asarray(scenario.target, dtype=np.float64)
    unreachable = 0
    reasons: set[str] = set()
    tip = rcm = float("nan")
    for k in range(round(scenario.duration_s / control_dt)):
        out = controller.step(q, scripted_command(scenario, k * control_dt), target, control_dt,
                              obstacles=obstacles)  # fmt: skip
        q = robot.integrate(q, out.u, control_dt)
        diagnostics = out.diagnostics
        if diagnostics.unreachable:
            unreachable += 1
            reasons.add(diagnostics.unreachable_reason)
        tip, rcm = diagnostics.tip_error_m, diagnostics.rcm_error_m
    reachable = unreachable == 0 and tip < PROBE_TOLERANCE_M and rcm < PROBE_TOLERANCE_M
    return {
        "reachable": bool(reachable),
        "probe_tip_error_m": float(tip),
        "probe_rcm_error_m": float(rcm),
        "probe_unreachable_steps": unreachable,
        "probe_reasons": sorted(reasons),
    }


def _run_measures(folder: Path, summary: dict[str, Any], velocity_limit: Any) -> dict[str, Any]:
    """NaN, collisions and holding still, from the run's time series and summary."""
    with np.load(folder / "timeseries.npz") as series:
        arrays = {key: series[key] for key in series.files}
    finite = all(bool(np.all(np.isfinite(arrays[k]))) for k in ("q", "u", "rcm", "tip"))
    numbers = [v for v in summary.values() if isinstance(v, float)]
    nan = int(not finite or any(math.isnan(v) for v in numbers))
    clearance = arrays.get("clearance")
    collisions = 0 if clearance is None or clearance.size == 0 else int(np.sum(clearance < 0.0))
    t, u = arrays["t"], arrays["u"]
    last = t >= t[-1] - 1.0
    limits = np.asarray(velocity_limit, dtype=np.float64)
    relative = np.sqrt(np.mean((u[last] / limits) ** 2, axis=0))
    return {
        "nan": nan,
        "collisions": collisions,
        "hold_rate_fraction": float(np.max(relative)),
    }


def _verdict(record: dict[str, Any]) -> dict[str, bool]:
    """Which parts of :data:`BAR` the run meets."""
    ok = {
        key: record.get(key) == BAR[key]
        for key in ("joint_limit_violations", "velocity_limit_violations", "collisions", "nan")
    }
    chatter = record.get("chatter_fraction")
    ok["chatter_fraction"] = chatter is not None and chatter <= BAR["chatter_fraction"]
    if record["reachable"]:
        rms = record.get("rcm_error_rms_m")
        ok["rcm_error_rms_m"] = bool(record.get("converged")) and rms is not None and rms <= 0.005
    else:
        ok["hold_rate_fraction"] = record["hold_rate_fraction"] <= HOLD_RATE_FRACTION
    return ok


#: Fields of a run's summary kept in its JSON line.
KEPT = (
    "converged",
    "convergence_time_s",
    "rcm_error_rms_m",
    "rcm_error_max_m",
    "tip_error_final_m",
    "joint_limit_violations",
    "velocity_limit_violations",
    "max_position_excess_rad",
    "max_velocity_excess_radps",
    "robot_side_clips",
    "chatter_fraction",
    "min_clearance_m",
    "sim_time_s",
    "wall_time_s",
)
#: Metrics whose worst run the aggregate names (larger is worse).
WORST = (
    "joint_limit_violations",
    "velocity_limit_violations",
    "max_position_excess_rad",
    "max_velocity_excess_radps",
    "collisions",
    "nan",
    "chatter_fraction",
    "rcm_error_rms_m",
    "rcm_error_max_m",
    "hold_rate_fraction",
)


def aggregate(records: list[dict[str, Any]], seed: int, count: int) -> dict[str, Any]:
    """Counts, medians and the worst run of each metric, with its scenario file.

    Args:
        records: The runs' JSON lines.
        seed: The battery's seed.
        count: The battery's planned number of runs.
    """
    reachable = [r for r in records if r["reachable"]]
    failures: dict[str, int] = {}
    for record in records:
        for key, ok in record["bar"].items():
            failures[key] = failures.get(key, 0) + int(not ok)

    def median(key: str, subset: list[dict[str, Any]]) -> float | None:
        values = [r[key] for r in subset if isinstance(r.get(key), (int, float))]
        return float(np.median(values)) if values else None

    worst: dict[str, Any] = {}
    for key in WORST:
        subset = reachable if key in ("rcm_error_rms_m", "rcm_error_max_m") else records
        if key == "hold_rate_fraction":
            subset = [r for r in records if not r["reachable"]]
        scored = [r for r in subset if isinstance(r.get(key), (int, float))]
        if scored:
            top = max(scored, key=lambda r: r[key])
            worst[key] = {"value": top[key], "run": top["scenario"], "file": top["file"]}
    return {
        "seed": seed,
        "planned": count,
        "finished": len(records),
        "reachable": len(reachable),
        "unreachable": len(records) - len(reachable),
        "converged": sum(bool(r.get("converged")) for r in records),
        "passed": sum(all(r["bar"].values()) for r in records),
        "failures": failures,
        "bar": BAR,
        "medians": {
            "rcm_error_rms_m (reachable)": median("rcm_error_rms_m", reachable),
            "convergence_time_s": median("convergence_time_s", records),
            "chatter_fraction": median("chatter_fraction", records),
            "robot_side_clips": median("robot_side_clips", records),
            "hold_rate_fraction (unreachable)": median(
                "hold_rate_fraction", [r for r in records if not r["reachable"]]
            ),
            "wall_time_s": median("wall_time_s", records),
        },
        "worst": worst,
    }


@dataclass(frozen=True)
class BatteryOptions:
    """How a battery runs.

    Attributes:
        control_dt: Control period [s].
        physics_dt: Physics time step [s].
        progress: Show a progress bar.
    """

    control_dt: float = 0.01
    physics_dt: float = 0.002
    progress: bool = True


def _read_records(path: Path) -> list[dict[str, Any]]:
    """The complete JSON lines of ``path`` (a line cut short by a crash is ignored)."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def _append_line(path: Path, record: dict[str, Any]) -> None:
    """Append ``record`` as one line (after a line a crash cut short, on a line of its own)."""
    cut = path.exists() and path.stat().st_size > 0 and path.read_bytes()[-1:] != b"\n"
    with path.open("a", encoding="utf-8") as handle:
        handle.write(("\n" if cut else "") + json.dumps(record) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def check_battery_arguments(count: int, seed: int) -> None:
    """Refuse a battery size outside ``[1, MAX_RUNS]`` or a negative seed.

    Raises:
        CaroteError: Naming the option and its valid range.
    """
    if isinstance(count, bool) or not 1 <= count <= MAX_RUNS:
        raise CaroteError(f"--random must lie in [1, {MAX_RUNS}], got {count}")
    if isinstance(seed, bool) or seed < 0:
        raise CaroteError(f"--seed must be a non-negative integer, got {seed}")


def run_orbit_battery(
    count: int, seed: int, out: str | Path, options: BatteryOptions | None = None
) -> dict[str, Any]:
    """Run ``count`` random scenarios of battery ``seed`` under ``out``; returns the aggregate.

    Args:
        count: Number of scenarios (indices ``0 .. count - 1``).
        seed: The battery's seed.
        out: The battery's folder (created): ``scenarios/``, ``runs/``, ``runs.jsonl``,
            ``aggregate.json``.
        options: Periods and progress (default: :class:`BatteryOptions`).

    Returns:
        The aggregate (:func:`aggregate`), with ``interrupted`` marks.

    Raises:
        CaroteError: An invalid ``count`` or ``seed``.
        OutputError: The folder cannot be written.
    """
    from carote.experiments.interrupts import StopRequest, interruption_marks
    from carote.experiments.orbit import run_orbit, scenario_from_file
    from carote.experiments.outputs import prepare_output_folder
    from carote.robots import youbot

    check_battery_arguments(count, seed)
    options = options or BatteryOptions()
    folder = prepare_output_folder(Path(out))
    scenarios = prepare_output_folder(folder / "scenarios")
    runs = prepare_output_folder(folder / "runs")
    lines = folder / "runs.jsonl"
    records = _read_records(lines)
    done = {r["scenario"] for r in records}
    velocity_limit = youbot().velocity_limit
    signal_name = ""
    indices: Any = range(count)
    with StopRequest() as stop:
        if options.progress:
            from rich.progress import track

            indices = track(indices, description=f"orbit battery {seed}")
        for index in indices:
            name = battery_name(seed, index)
            if name in done:
                continue
            if stop.signal:
                signal_name = stop.signal
                break
            path = scenarios / f"{name}.toml"
            if not path.exists():
                data = random_orbit_scenario(seed, index)
                comment = (
                    f"Scenario {index} of the random orbit battery of seed {seed} "
                    "(carote.experiments.orbit_battery).\nRe-run: carote experiment orbit "
                    f"--scenario-file {name}.toml --out OUT"
                )
                write_atomic(path, scenario_toml(data, comment).encode("utf-8"))
            scenario = scenario_from_file(path, options.control_dt)
            started = time.perf_counter()
            summary = run_orbit(
                scenario,
                runs,
                options.control_dt,
                options.physics_dt,
                progress=False,
                plot=False,
            )
            if summary.get("interrupted"):
                signal_name = str(summary.get("interrupted_by", "SIGINT"))
                break
            record: dict[str, Any] = {"scenario": name, "file": str(path)}
            record.update({key: summary.get(key) for key in KEPT})
            record["architecture"] = scenario.network.get("architecture", "operator-side")
            record["obstacles"] = len(scenario.obstacles)
            record.update(scenario.disturbances)
            record.update(reachable_probe(scenario, options.control_dt))
            record.update(_run_measures(runs / f"orbit_{name}", summary, velocity_limit))
            record["bar"] = _verdict(record)
            record["battery_wall_s"] = time.perf_counter() - started
            _append_line(lines, record)
            records.append(record)
            _write_aggregate(folder, records, seed, count, "")
    result = _write_aggregate(folder, records, seed, count, signal_name)
    result.update(interruption_marks(signal_name))
    return result


def _write_aggregate(
    folder: Path, records: list[dict[str, Any]], seed: int, count: int, signal_name: str
) -> dict[str, Any]:
    from carote.experiments.interrupts import interruption_marks

    result = aggregate(records, seed, count)
    result.update(interruption_marks(signal_name))
    text = json.dumps(result, indent=2) + "\n"
    write_atomic(folder / "aggregate.json", text.encode("utf-8"))
    return result


def run_orbit_battery_cli(count: int, seed: int, out: str, as_json: bool) -> int:
    """``carote experiment orbit --random N``: run the battery, print the aggregate.

    Returns:
        The exit code: 0, or 128 + the signal's number when interrupted (results kept).
    """
    from carote.experiments.interrupts import EXIT_CODES

    check_battery_arguments(count, seed)
    result = run_orbit_battery(count, seed, out, BatteryOptions(progress=not as_json))
    if as_json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"{result['finished']}/{result['planned']} runs, {result['passed']} within the bar; "
            f"failures by measure: {json.dumps(result['failures'])}; {out}/aggregate.json"
        )
    if result.get("interrupted"):
        print(
            f"carote: error: interrupted after {result['finished']} run(s); run again to resume "
            f"in {out}/",
            file=sys.stderr,
        )
        return EXIT_CODES.get(str(result.get("interrupted_by")), 130)
    return 0
