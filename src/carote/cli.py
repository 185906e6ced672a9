"""The ``carote`` command-line interface.

Commands:
    carote info youbot                       model table and home-pose kinematics of the youBot
    carote info --urdf FILE ...              the same for any URDF arm on a chosen base
    carote experiment vo --figure F --out D  reproduce a figure of thesis chapter 5
    carote report vo --out D                 HTML page: thesis claims beside our numbers
    carote report contact --out D            HTML page of the chapter-4 contact claims
    carote vo triplet I1 I2 I3 --camera C    relative poses of three images
    carote vo sequence DIR --camera C        the same for consecutive triplets of a folder
    carote experiment orbit --scenario S     a chapter-3 scenario in MuJoCo
    carote experiment orbit --random N       a battery of N random scenarios (issue 13)
    carote experiment observer --scenario S  contact detection by the momentum observer
    carote report orbit --out D              HTML page of the orbit scenarios
    carote report carote --out D             HTML page: unaware / aware / oracle side by side
    carote demo                              the cyclic 3D task (fig. 3.9a), report in ./out/
    carote identify --method M --out D       dynamic identification of the youBot arm (2.2.3)
    carote console [--scenario S]            browser operator console (viser), live orbit mode
    carote replay DIR                        a rosbag2 recording played back into the console
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np
from rich.console import Console
from rich.table import Table

from carote import __version__
from carote.errors import CaroteError
from carote.kinematics import evaluate_manipulability, inverse_condition, jacobian, manipulability
from carote.robots import MobileManipulator, youbot

BUILTIN_ROBOTS = ("youbot",)

#: Exit code of a command refused for bad input (argparse's code for usage errors).
BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one ``carote: error: ...`` line (exit 2)."""

    def error(self, message: str) -> NoReturn:
        """Print one line naming the command and the problem, then exit with code 2."""
        command = self.prog.removeprefix("carote").strip()
        where = f"{command}: " if command else ""
        self.exit(BAD_INPUT, f"carote: error: {where}{message} (see '{self.prog} --help')\n")


def _load_robot(args: argparse.Namespace) -> MobileManipulator:
    if args.urdf is not None:
        if args.robot is not None:
            raise CaroteError(
                f"give a built-in robot ({args.robot!r}) or --urdf FILE, not both: --urdf "
                "loads the URDF instead of a built-in robot"
            )
        joints = args.arm_joints.split(",") if args.arm_joints else None
        return MobileManipulator.from_urdf(
            args.urdf, base=args.base or "holonomic", ee_frame=args.ee_frame, arm_joints=joints
        )
    for option, value in (("--ee-frame", args.ee_frame), ("--arm-joints", args.arm_joints)):
        if value is not None:
            raise CaroteError(f"{option} applies to --urdf FILE only, not to built-in robots")
    if args.robot is None:
        raise CaroteError(f"name a robot ({', '.join(BUILTIN_ROBOTS)}) or pass --urdf FILE")
    if args.robot not in BUILTIN_ROBOTS:
        raise CaroteError(
            f"unknown robot {args.robot!r}; built-in robots are: {', '.join(BUILTIN_ROBOTS)}"
        )
    return youbot(base=args.base or "holonomic")


def model_summary(robot: MobileManipulator) -> dict[str, Any]:
    """Model table and kinematics at the home configuration, as plain data."""
    q = robot.home()
    frame = robot.ee_frame
    evaluation = evaluate_manipulability(robot, q, frame, "position")
    sigma = np.linalg.svd(jacobian(robot, q, frame), compute_uv=False)
    joints = [
        {
            "name": name,
            "lower": float(robot.position_lower[i]),
            "upper": float(robot.position_upper[i]),
            "velocity_limit": float(robot.velocity_limit[i]) if i < robot.n_a else None,
        }
        for i, name in enumerate(robot.joint_names)
    ]
    commands = [
        {"name": name, "velocity_limit": float(robot.velocity_limit[i])}
        for i, name in enumerate(robot.command_names)
    ]
    return {
        "name": robot.name,
        "base": robot.base.kind,
        "n_a": robot.n_a,
        "n": robot.n,
        "n_u": robot.n_u,
        "ee_frame": frame,
        "joints": joints,
        "commands": commands,
        "frames": list(robot.frame_names),
        "home": {
            "q": q.tolist(),
            "ee_pose": evaluation.pose.tolist(),
            "manipulability_position": evaluation.w,
            "manipulability_full": manipulability(robot, q, frame, "full"),
            "inverse_condition_position": inverse_condition(robot, q, frame, "position"),
            "jacobian_singular_values": sigma.tolist(),
        },
    }


def _print_summary(summary: dict[str, Any], console: Console) -> None:
    console.print(
        f"[bold]{summary['name']}[/bold]: {summary['base']} base, n_a = {summary['n_a']}, "
        f"n = {summary['n']}, n_u = {summary['n_u']}, end effector {summary['ee_frame']!r}"
    )
    table = Table(title="Generalized coordinates q = (q_a, q_b)")
    for column in ("#", "coordinate", "lower", "upper", "command", "|u| max"):
        table.add_column(column, justify="right" if column != "coordinate" else "left")
    commands = summary["commands"]
    for i in range(max(len(summary["joints"]), len(commands))):
        joint = summary["joints"][i] if i < len(summary["joints"]) else None
        command = commands[i] if i < len(commands) else None
        table.add_row(
            str(i),
            joint["name"] if joint else "",
            f"{joint['lower']:.4f}" if joint else "",
            f"{joint['upper']:.4f}" if joint else "",
            command["name"] if command else "",
            f"{command['velocity_limit']:.4f}" if command else "",
        )
    console.print(table)
    console.print(f"Frames ({len(summary['frames'])}): " + ", ".join(summary["frames"]))
    home = summary["home"]
    pose = np.array(home["ee_pose"])
    console.print(
        "\n[bold]At the home configuration[/bold] q = "
        + np.array2string(np.array(home["q"]), precision=4, max_line_width=200)
    )
    console.print("world_T_ee =\n" + np.array2string(pose, precision=4, suppress_small=True))
    console.print(f"manipulability w (position rows) = {home['manipulability_position']:.6g}")
    console.print(f"manipulability w (all six rows)  = {home['manipulability_full']:.6g}")
    console.print(f"inverse condition (position)     = {home['inverse_condition_position']:.6g}")
    console.print(
        "singular values of J (6 x n_u)   = "
        + ", ".join(f"{s:.4g}" for s in home["jacobian_singular_values"])
    )


def _cmd_info(args: argparse.Namespace) -> int:
    summary = model_summary(_load_robot(args))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary, Console())
    return 0


def _pattern(text: str) -> tuple[int, int]:
    try:
        columns, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pattern must look like 9x6, got {text!r}") from None
    if columns < 3 or rows < 3:  # OpenCV's chessboard detector rejects sides under 3 corners
        raise argparse.ArgumentTypeError(f"pattern needs at least 3x3 inner corners, got {text!r}")
    return columns, rows


def _cmd_experiment_vo(args: argparse.Namespace) -> int:
    from carote.experiments.vo import run_vo_figure

    summary = run_vo_figure(args.figure, args.out, seed=args.seed, progress=not args.json)
    if args.json:
        print(json.dumps(summary.values, indent=2))
    else:
        Console().print(f"figure {args.figure} written to {args.out}/fig{args.figure}/")
    values = summary.values
    done = len(values.get("triplets") or values.get("iterations") or [])
    return _interrupted(
        values, f"{done} triplet(s)", f"{args.out}/fig{args.figure}/ (run again to resume)"
    )


def _cmd_experiment_orbit(args: argparse.Namespace) -> int:
    from carote.experiments.orbit import builtin_scenario, run_orbit, scenario_from_file
    from carote.experiments.outputs import prepare_output_folder

    given = [args.scenario, args.scenario_file, args.random]
    if sum(g is not None for g in given) != 1:
        raise CaroteError(
            "give exactly one of --scenario NAME, --scenario-file FILE.toml or --random N"
        )
    if args.random is not None:
        from carote.experiments.orbit_battery import run_orbit_battery_cli

        return run_orbit_battery_cli(args.random, args.seed, args.out, args.json)
    prepare_output_folder(args.out)
    if args.scenario is not None:
        scenario = builtin_scenario(args.scenario)
    else:
        scenario = scenario_from_file(args.scenario_file)
    params = None
    if args.params is not None:
        from carote.experiments.orbit import experiment_params
        from carote.teleop import load_orbit_params

        params = load_orbit_params(args.params, experiment_params())
    if args.record is not None:
        _require_extra("rosbags", "record", "experiment orbit --record")
    summary = run_orbit(
        scenario, args.out, progress=not args.json, params=params, record=args.record
    )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_orbit_summary(summary, Console())
    return _orbit_interrupted(summary, f"{args.out}/orbit_{scenario.name}")


def _orbit_interrupted(summary: dict[str, Any], folder: str) -> int:
    """:func:`_interrupted` for an orbit run, which tells the simulated time it reached."""
    if not summary.get("interrupted"):
        return 0
    done = f"{summary['sim_time_s']:.2f} s of {summary['planned_time_s']:.2f} s simulated"
    return _interrupted(summary, done, f"{folder}/")


def _interrupted(summary: dict[str, Any], done: str, results: str) -> int:
    """0 for a complete run; for an interrupted one, a line on stderr and 128 + the signal.

    Args:
        summary: The experiment's summary (``interrupted``, ``interrupted_by``).
        done: How far the run got, e.g. ``"3 triplet(s)"``.
        results: Where its partial results are.
    """
    from carote.experiments.interrupts import EXIT_CODES

    if not summary.get("interrupted"):
        return 0
    signal_name = str(summary.get("interrupted_by", ""))
    print(
        f"carote: error: interrupted by {signal_name} after {done}; partial results in {results}",
        file=sys.stderr,
    )
    return EXIT_CODES.get(signal_name, 130)


def _cmd_experiment_observer(args: argparse.Namespace) -> int:
    from carote.experiments.observer import run_observer_experiment

    summary = run_observer_experiment(
        args.scenario,
        args.out,
        duration=args.duration,
        progress=not args.json,
        model_path=args.model,
    )
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    table = Table(title=f"observer scenario {args.scenario}: comparison")
    for column in summary["comparison"][0]:
        table.add_column(column, justify="left" if column == "variant" else "right")
    for row in summary["comparison"]:
        table.add_row(*("n/a" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)
                        for v in row.values()))  # fmt: skip
    Console().print(table)
    Console().print(f"targets met: {summary['targets_met']}")
    return 0


def _print_orbit_summary(summary: dict[str, Any], console: Console) -> None:
    table = Table(title=f"orbit scenario {summary['scenario']}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if key in ("scenario", "thesis_claim"):
            continue
        table.add_row(
            key,
            "n/a" if value is None else f"{value:.4g}" if isinstance(value, float) else str(value),
        )
    console.print(table)


def _cmd_report_orbit(args: argparse.Namespace) -> int:
    from carote.experiments.report_orbit import render_orbit_report

    print(render_orbit_report(args.out))
    return 0


def _cmd_report_carote(args: argparse.Namespace) -> int:
    from carote.experiments.report_carote import render_carote_report

    print(render_carote_report(args.out))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from carote.experiments.orbit import load_scenario, run_orbit
    from carote.experiments.outputs import prepare_output_folder
    from carote.experiments.report_orbit import render_orbit_report

    prepare_output_folder(args.out)
    console = Console()
    summary = run_orbit(load_scenario("fig3.9a"), args.out, progress=True)
    _print_orbit_summary(summary, console)
    if summary.get("interrupted"):
        return _orbit_interrupted(summary, f"{args.out}/orbit_fig3.9a")
    console.print(f"report: {render_orbit_report(args.out)}")
    return 0


def _cmd_report_contact(args: argparse.Namespace) -> int:
    from carote.experiments.report_contact import render_contact_report

    print(render_contact_report(args.out))
    return 0


def _cmd_report_vo(args: argparse.Namespace) -> int:
    from carote.experiments.report_vo import render_vo_report

    print(render_vo_report(args.out))
    return 0


def _print_triplet(report: Any, console: Console) -> None:
    from rich.markup import escape

    data = report.as_dict()
    table = Table(title=escape(" / ".join(data["images"])))
    for column in ("pair", "rotation vector [deg]", "t (unit)", "matches"):
        table.add_column(escape(column))
    for name, pose in data["pairs"].items():
        table.add_row(
            name,
            ", ".join(f"{v:+.3f}" for v in pose["rotation_vector_deg"]),
            ", ".join(f"{v:+.4f}" for v in pose["t"]),
            str(pose["correspondences"]),
        )
    console.print(table)
    console.print(
        f"{data['mode']}: e_e = {data['e_e']:.3e}, e_c = {data['e_c']:.3e}, e_r = {data['e_r']:.3e}"
        f" after {data['iterations']} iterations",
        markup=False,
    )


def _cmd_vo_triplet(args: argparse.Namespace) -> int:
    from carote.vision.pipeline import triplet_from_images

    report = triplet_from_images(
        args.images,
        args.camera,
        args.pattern,
        args.features,
        args.mode,
        no_distortion=args.no_distortion,
    )
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        _print_triplet(report, Console())
    return 0


def _cmd_vo_sequence(args: argparse.Namespace) -> int:
    from carote.vision.pipeline import sequence_from_folder

    sequence = sequence_from_folder(
        args.folder,
        args.camera,
        args.pattern,
        args.features,
        args.mode,
        no_distortion=args.no_distortion,
    )
    for skipped in sequence.skipped:  # reported, not fatal: the other triplets are still refined
        print(f"carote: warning: {skipped.reason}; skipped", file=sys.stderr)
    if args.json:
        print(json.dumps([r.as_dict() for r in sequence.triplets], indent=2))
    else:
        console = Console()
        for report in sequence.triplets:
            _print_triplet(report, console)
    return 0


class _OneLineErrorParser(argparse.ArgumentParser):
    """A parser whose usage errors are one ``carote: error:`` line and exit code 2 (vo commands)."""

    def error(self, message: str) -> NoReturn:
        """Print one line naming the command and the problem, then exit with code 2."""
        command = self.prog.removeprefix("carote ").strip()
        self.exit(2, f"carote: error: {command}: {message} (see '{self.prog} --help')\n")


def _add_vo_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--camera",
        required=True,
        help="OpenCV YAML/XML (or ROS camera_info YAML) with camera_matrix and "
        "distortion_coefficients",
    )
    parser.add_argument(
        "--no-distortion",
        action="store_true",
        help="the images are rectified: the camera file has no distortion_coefficients",
    )
    parser.add_argument(
        "--pattern",
        type=_pattern,
        default=(9, 6),
        help="inner corners, one side even and one odd, in either order (default 9x6)",
    )
    parser.add_argument("--features", choices=("orb", "sift"), help="match features instead")
    parser.add_argument("--mode", choices=("unconstrained", "soft", "hard"), default="hard")
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")


def _console_scenario(args: argparse.Namespace) -> Any:
    from carote.experiments.orbit import builtin_scenario, scenario_from_file

    if args.scenario is not None and args.scenario_file is not None:
        raise CaroteError("give at most one of --scenario NAME or --scenario-file FILE.toml")
    if args.scenario_file is not None:
        return scenario_from_file(args.scenario_file)
    return builtin_scenario(args.scenario or "fig3.3")


def _require_extra(module: str, extra: str, command: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CaroteError(
            f"carote {command} needs the optional extra {extra!r} (module {module!r} is "
            f"missing): pip install 'carote[{extra}]'"
        )


def _cmd_console(args: argparse.Namespace) -> int:
    scenario = _console_scenario(args)
    if args.benchmark is not None:
        if not 0.0 < args.benchmark <= 3600.0:
            raise CaroteError(f"--benchmark: seconds must be in (0, 3600], got {args.benchmark}")
        from carote.console import run_benchmark

        result = run_benchmark(scenario, args.benchmark, realtime=not args.no_realtime)
        print("\n".join(result.lines()))
        return 0
    _require_extra("viser", "console", "console")
    if not 0 <= args.port <= 65535:
        raise CaroteError(f"--port must be in [0, 65535], got {args.port}")
    from carote.console.server import serve_console

    serve_console(scenario, args.host, args.port, args.record, realtime=not args.no_realtime)
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    _require_extra("viser", "console", "replay")
    from carote.console.replay import serve_replay

    if not args.speed >= 1.0:
        raise CaroteError(f"--speed must be >= 1 (1x or faster), got {args.speed}")
    serve_replay(args.folder, _console_scenario(args), args.host, args.port, args.speed)
    return 0


def _add_console_commands(sub: Any, scenarios: Any) -> None:
    """``carote console`` (issue 14)."""
    console = sub.add_parser(
        "console",
        help="browser operator console: drive the MuJoCo youBot in orbit mode live (viser)",
        description="Serves a page at http://HOST:PORT with the camera image, the 3D scene, "
        "sliders, an enable (dead-man) switch and STOP; Ctrl-C stops. See docs/console.md.",
    )
    console.add_argument("--scenario", metavar="NAME", help=f"scene: {', '.join(scenarios)}")
    console.add_argument("--scenario-file", metavar="FILE.toml", help="a scenario file")
    console.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    console.add_argument("--port", type=int, default=8080, help="TCP port (8080; 0: any)")
    console.add_argument("--record", metavar="DIR", help="folder of the record toggle's bags")
    console.add_argument(
        "--benchmark",
        type=float,
        metavar="SECONDS",
        help="run headless for SECONDS and print the control period p99, the longest "
        "period and the camera frames/s",
    )
    console.add_argument(
        "--no-realtime",
        action="store_true",
        help="do not ask for SCHED_FIFO scheduling of the control thread",
    )
    console.set_defaults(func=_cmd_console)
    replay = sub.add_parser(
        "replay",
        help="play a rosbag2 recording back into the console page (view only)",
        description="Serves the console page and shows the recorded steps at their stamps "
        "(divided by --speed). Ctrl-C stops.",
    )
    replay.add_argument(
        "folder", metavar="DIR", help="a recording (console or experiment --record)"
    )
    replay.add_argument("--speed", type=float, default=1.0, help="playback speed (>= 1, 1x)")
    replay.add_argument("--scenario", metavar="NAME", help="scene of the obstacles (fig3.3)")
    replay.add_argument("--scenario-file", metavar="FILE.toml", help="a scenario file")
    replay.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    replay.add_argument("--port", type=int, default=8080, help="TCP port (8080; 0: any)")
    replay.set_defaults(func=_cmd_replay)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``carote`` command (one sub-command per task)."""
    from carote.experiments.orbit_scenarios import SCENARIOS

    parser = _Parser(
        prog="carote",
        description="Contact-aware, robust, semi-autonomous teleoperation of mobile manipulators.",
    )
    parser.add_argument("--version", action="version", version=f"carote {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = sub.add_parser(
        "info",
        help="show a robot model and its kinematics at the home configuration",
        description="Table of joints, limits and frames, then the end-effector pose, manipulability "
        "and the singular values of the Jacobian at the home configuration.",
    )
    info.add_argument("robot", nargs="?", help=f"built-in robot: {', '.join(BUILTIN_ROBOTS)}")
    info.add_argument("--urdf", help="path of a URDF to load instead of a built-in robot")
    info.add_argument("--base", choices=("fixed", "holonomic", "unicycle"), help="mobile base type")
    info.add_argument("--ee-frame", help="end-effector frame (with --urdf)")
    info.add_argument("--arm-joints", help="comma-separated joints that move (with --urdf)")
    info.add_argument("--json", action="store_true", help="print JSON instead of tables")
    info.set_defaults(func=_cmd_info)

    experiment = sub.add_parser("experiment", help="reproduce a thesis experiment")
    experiments = experiment.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")
    vo = experiments.add_parser(
        "vo",
        help="figures 5.1-5.5: three-view refinement on a synthetic chessboard",
        description="Writes PNG plots, raw errors (npz) and summary.json under OUT/figF/; "
        "per-triplet results are cached, so an interrupted run resumes.",
    )
    vo.add_argument("--figure", required=True, choices=("5.1", "5.2", "5.3", "5.4", "5.5"))
    vo.add_argument("--out", required=True, help="output folder")
    vo.add_argument("--seed", type=int, default=0, help="seed of the data and of the triplets")
    vo.add_argument("--json", action="store_true", help="print the summary as JSON")
    vo.set_defaults(func=_cmd_experiment_vo)

    orbit = experiments.add_parser(
        "orbit",
        help="chapter-3 scenarios: scripted orbit-mode teleoperation of the youBot in MuJoCo",
        description="Writes orbit.png, timeseries.npz and summary.json under OUT/orbit_NAME/. "
        "Ctrl-C (or SIGTERM) stops the run and writes what was simulated so far, marked "
        '"interrupted": true (exit code 130, or 143 for SIGTERM).',
        epilog="The scenario file format is described in docs/scenarios.md.",
    )
    orbit.add_argument(
        "--scenario", metavar="NAME", help=f"built-in scenario: {', '.join(SCENARIOS)}"
    )
    orbit.add_argument(
        "--scenario-file", metavar="FILE.toml", help="a scenario TOML file of your own"
    )
    orbit.add_argument(
        "--params",
        help="controller parameters (TOML, or YAML by suffix) that the scenario's "
        "[controller] table starts from",
    )
    orbit.add_argument(
        "--random",
        type=int,
        metavar="N",
        help="a battery of N random scenarios (docs/orbit_battery.md), resumable in --out",
    )
    orbit.add_argument("--seed", type=int, default=0, help="seed of the --random battery")
    orbit.add_argument("--out", required=True, help="output folder")
    orbit.add_argument(
        "--record",
        metavar="DIR",
        help="also write a rosbag2 recording (MCAP) of every step to the new folder DIR "
        "(extra 'record'; topics in docs/console.md)",
    )
    orbit.add_argument("--json", action="store_true", help="print the summary as JSON")
    orbit.set_defaults(func=_cmd_experiment_orbit)
    from carote.experiments.contact_cli import add_contact_experiment  # light: no extra imported

    add_contact_experiment(experiments)
    from carote.experiments.carote_cli import add_carote_experiment

    add_carote_experiment(experiments)

    observer = experiments.add_parser(
        "observer",
        help="issue 10: momentum-observer contact detection and isolation on the youBot in MuJoCo",
        description="Writes residual.png, timeseries.npz, thresholds.json and summary.json "
        "under OUT/observer_NAME/.",
    )
    observer.add_argument(
        "--scenario",
        required=True,
        choices=("push", "push-moving", "collision", "base-acceleration"),
    )
    observer.add_argument("--out", required=True, help="output folder")
    observer.add_argument(
        "--duration", type=float, help="simulated time [s] (default per scenario)"
    )
    observer.add_argument(
        "--model",
        help="identified model (parameters.json of carote identify): adds the "
        "'identified model' row to the comparison",
    )
    observer.add_argument("--json", action="store_true", help="print the summary as JSON")
    observer.set_defaults(func=_cmd_experiment_observer)

    report = sub.add_parser("report", help="render a reproduction report")
    reports = report.add_subparsers(dest="report", required=True, metavar="REPORT")
    report_vo = reports.add_parser("vo", help="chapter 5: thesis claims beside our numbers")
    report_vo.add_argument("--out", required=True, help="folder holding the figures")
    report_vo.set_defaults(func=_cmd_report_vo)
    report_contact = reports.add_parser(
        "contact", help="chapter 4: flipper-contact claims beside our numbers"
    )
    report_contact.add_argument("--out", required=True, help="folder of experiment contact")
    report_contact.set_defaults(func=_cmd_report_contact)
    report_orbit = reports.add_parser(
        "orbit", help="chapter 3: scenarios beside the thesis's claims"
    )
    report_orbit.add_argument("--out", required=True, help="folder holding the orbit_* results")
    report_orbit.set_defaults(func=_cmd_report_orbit)
    report_carote = reports.add_parser(
        "carote", help="issue 15: the contact-aware loop's unaware, aware and oracle runs"
    )
    report_carote.add_argument("--out", required=True, help="folder holding the carote_* results")
    report_carote.set_defaults(func=_cmd_report_carote)

    _add_console_commands(sub, SCENARIOS)
    demo = sub.add_parser(
        "demo", help="the cyclic 3D orbit task (fig. 3.9a) in MuJoCo, with a summary and a report"
    )
    demo.add_argument("--out", default="out", help="output folder (default ./out)")
    demo.set_defaults(func=_cmd_demo)

    vision = sub.add_parser("vo", help="relative poses from real images (chapter 5)")
    vision_sub = vision.add_subparsers(
        dest="vo", required=True, metavar="COMMAND", parser_class=_OneLineErrorParser
    )
    triplet = vision_sub.add_parser("triplet", help="three images: refined pair-wise poses")
    triplet.add_argument("images", nargs=3, help="three image files")
    _add_vo_options(triplet)
    triplet.set_defaults(func=_cmd_vo_triplet)
    sequence = vision_sub.add_parser("sequence", help="consecutive triplets of a folder")
    sequence.add_argument("folder", help="folder of images (sorted by name)")
    _add_vo_options(sequence)
    sequence.set_defaults(func=_cmd_vo_sequence)
    _add_identify_command(sub)

    from carote.datasets.contact_cli import add_contact_commands

    add_contact_commands(sub)  # carote contact dataset | show (issue 11)
    return parser


def _add_identify_command(sub: Any) -> None:
    """``carote identify``: dynamic identification of the youBot arm from MuJoCo data."""

    def run(args: argparse.Namespace) -> int:
        from carote.experiments.identify import run_identification

        summary = run_identification(
            args.robot,
            args.duration,
            args.seed,
            args.noise,
            args.method,
            args.out,
            progress=not args.json,
        )
        print(json.dumps(summary, indent=2) if args.json else _identify_table(summary))
        return 0

    def _identify_table(summary: dict[str, Any]) -> str:
        rows = [f"{key}: {summary[key]}" for key in ("method", "base_parameter_count")]
        rows += [f"{key}: {summary[key]:.4g}" for key in ("condition_number",)]
        rows += [
            f"validation_relative_rms[{j}]: {v:.3%}"
            for j, v in summary["validation_relative_rms"].items()
        ]
        return "\n".join(rows)

    identify = sub.add_parser(
        "identify",
        help="identify the arm's dynamic parameters from MuJoCo data (thesis 2.2.3)",
        description="Writes parameters.json, validation.png and summary.json under OUT.",
    )
    identify.add_argument("--robot", default="youbot", help="robot with a MuJoCo scene (youbot)")
    identify.add_argument("--duration", type=float, default=60.0, help="recording length [s]")
    identify.add_argument("--seed", type=int, default=0, help="seed of excitation and noise")
    identify.add_argument("--noise", default="default", help="sensor noise: none, default, high")
    identify.add_argument("--method", default="wls", choices=("ols", "wls", "consistent"))
    identify.add_argument("--out", required=True, help="output folder")
    identify.add_argument("--json", action="store_true", help="print the summary as JSON")
    identify.set_defaults(func=run)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``carote`` console script.

    Bad input (a :class:`CaroteError`, or a file that cannot be read or written) gives one line
    ``carote: error: ...`` on stderr and exit code 2; a Ctrl-C outside an experiment's loop
    gives one line and 130.
    """
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CaroteError as exc:
        _error(str(exc))
        return BAD_INPUT
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        _error(f"{where}{exc.strerror or exc}")
        return BAD_INPUT
    except KeyboardInterrupt:
        _error("interrupted")
        return 130


def _error(message: str) -> None:
    """One line on stderr (a message's own line breaks are folded)."""
    print(f"carote: error: {' '.join(message.split())}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
