"""Chapter-3 experiment runner: scenario files, the scripted operator, outputs and the report."""

from __future__ import annotations

import json
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from carote.cli import main
from carote.errors import ConfigurationError, InputError, ScenarioError
from carote.experiments.orbit import load_scenario, run_orbit, scripted_command
from carote.experiments.orbit_scenarios import CLAIMS, SCENARIOS

SHORT = """
[operator]
waypoints = [[180.0, 0.0, 0.5, 2.5], [170.0, -5.0, 0.55, 1.5]]
[target]
position = [1.1, 0.0, 0.30]
[[obstacles]]
type = "sphere"
center = [2.0, 2.0, 0.3]
size = [0.1]
[disturbances]
localization_noise_m = 0.001
seed = 3
"""

REQUIRED = {
    "rcm_error_max_m",
    "rcm_error_rms_m",
    "tip_error_final_m",
    "convergence_time_s",
    "joint_limit_violations",
    "velocity_limit_violations",
    "max_position_excess_rad",
    "max_velocity_excess_radps",
    "converged",
    "chatter_fraction",
    "rate_sign_changes_per_s",
    "min_clearance_m",
    "manipulability_start",
    "manipulability_end",
    "sim_time_s",
    "wall_time_s",
}


def test_every_builtin_scenario_parses() -> None:
    assert len(SCENARIOS) > 0
    for name in sorted(SCENARIOS):
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.duration_s > 0
        assert CLAIMS.get(name), f"{name} has no thesis claim for the report"
    # Names other code refers to: the demo (fig3.9a), the report's own checks (obstacle, noise)
    # and the selections below (fig3.10, delay).
    assert set(SCENARIOS) >= {"fig3.3", "fig3.9a", "fig3.10", "obstacle", "noise", "delay"}
    assert all(load_scenario(f"fig3.1{k}").frames == 6 for k in (1, 2, 3))
    assert load_scenario("fig3.10").sweep == (
        "self_collision_threshold_m",
        (4.0, 18.0),
        (0.3, 0.7),
    )


def test_scripted_operator_eases_between_waypoints() -> None:
    scenario = load_scenario(SHORT)
    assert scripted_command(scenario, 0.0).longitude_deg == 180.0
    assert scripted_command(scenario, 2.5).longitude_deg == 180.0
    middle = scripted_command(scenario, 2.5 + 0.75)
    assert middle.longitude_deg == pytest.approx(175.0)
    assert middle.radius_m == pytest.approx(0.525)
    assert scripted_command(scenario, 10.0).latitude_deg == pytest.approx(-5.0)


def test_bad_scenarios() -> None:
    with pytest.raises(ScenarioError, match=r"^scenario: operator is missing \(a table"):
        load_scenario("[target]\nposition = [1, 0, 0]\n")
    with pytest.raises(ScenarioError, match=r"waypoints\[0\]: must be a row of 4 numbers"):
        load_scenario("[operator]\nwaypoints = [[180.0, 0.0, 0.5]]\n")
    with pytest.raises(ScenarioError, match=r"waypoints\[0\]\[3\]: duration_s must lie in"):
        load_scenario("[operator]\nwaypoints = [[180.0, 0.0, 0.5, 0.0]]\n")
    with pytest.raises(ScenarioError, match="disturbances: unknown key 'lag'"):
        load_scenario("[operator]\nwaypoints = [[180.0, 0.0, 0.5, 1.0]]\n[disturbances]\nlag = 1\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario("[operator\n")
    with pytest.raises(ScenarioError, match="cannot read the scenario file"):
        load_scenario("/no/such/file.toml")


def test_run_writes_plots_series_and_summary(tmp_path) -> None:  # type: ignore[no-untyped-def]
    summary = run_orbit(load_scenario(SHORT, "short"), tmp_path, progress=False)
    folder = tmp_path / "orbit_short"
    assert set(summary) >= REQUIRED
    assert summary["rcm_error_max_m"] < 1.5e-2
    assert summary["convergence_time_s"] is not None
    assert summary["convergence_time_s"] < 3.0
    # Limits are checked at every physics step (5 per control period); the plant's own limit
    # claim is test_noise_free_scenarios_never_pass_a_limit_on_the_plant's.
    assert summary["physics_steps_checked"] == 400 * 5
    assert (summary["velocity_limit_violations"] == 0) == (
        summary["max_velocity_excess_radps"] <= summary["limit_tolerance"]
    )
    assert summary["min_clearance_m"] > 1.0
    assert (folder / "orbit.png").stat().st_size > 10_000
    with np.load(folder / "timeseries.npz") as series:
        assert series["u"].shape == (400, 8)
    assert json.loads((folder / "summary.json").read_text())["sim_time_s"] == pytest.approx(4.0)


def test_cli_orbit_experiment_and_report(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    scenario = tmp_path / "mine.toml"
    scenario.write_text(SHORT)
    assert (
        main(
            [
                "experiment",
                "orbit",
                "--scenario-file",
                str(scenario),
                "--out",
                str(tmp_path),
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["scenario"] == "mine"
    assert main(["report", "orbit", "--out", str(tmp_path)]) == 0
    assert "mine" in (tmp_path / "report_orbit.html").read_text()
    assert main(["experiment", "orbit", "--out", str(tmp_path)]) == 2
    assert "exactly one of" in capsys.readouterr().err


def test_cli_params_file_sets_the_controller(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    scenario = tmp_path / "brief.toml"
    scenario.write_text("[operator]\nwaypoints = [[180.0, 0.0, 0.5, 0.3]]\n")
    params = tmp_path / "gains.yaml"
    params.write_text("rcm_gain: 3.5\nlimits:\n  radius_max_m: 1.1\n")
    args = ["experiment", "orbit", "--scenario-file", str(scenario), "--out", str(tmp_path)]
    assert main([*args, "--params", str(params), "--json"]) == 0
    capsys.readouterr()
    used = json.loads((tmp_path / "orbit_brief" / "controller_params.json").read_text())
    assert used["rcm_gain"] == 3.5
    assert used["limits"]["radius_max_m"] == 1.1
    assert used["locked_joints"] == ["arm_joint_5"]  # the experiment default is kept
    params.write_text("rcm_gian: 3.5\n")
    assert main([*args, "--params", str(params)]) == 2
    assert "rcm_gian" in capsys.readouterr().err


SWEEP = """
[operator]
waypoints = [[180.0, 15.0, 0.5, 4.0]]
[controller]
self_collision_gain = 2.0
[sweep]
parameter = "self_collision_threshold_m"
times = [1.0, 3.5]
values = [0.3, 0.7]
"""


def test_swept_parameter_is_logged_and_summarized(tmp_path) -> None:  # type: ignore[no-untyped-def]
    summary = run_orbit(load_scenario(SWEEP, "sweep"), tmp_path, progress=False)
    with np.load(tmp_path / "orbit_sweep" / "timeseries.npz") as series:
        swept, self_distance = series["swept"], series["self_distance"]
    assert swept[0] == pytest.approx(0.3)
    assert swept[-1] == pytest.approx(0.7)
    assert np.all(np.diff(swept) >= 0.0)
    assert np.all(np.isfinite(self_distance))
    assert summary["swept_parameter"] == "self_collision_threshold_m"
    assert summary["self_distance_sweep_end_m"] > summary["self_distance_sweep_start_m"]
    assert summary["rcm_error_max_during_sweep_m"] < 1.5e-2


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ('parameter = "shoulder_frame"\ntimes = [0.0, 1.0]\nvalues = [1.0, 2.0]', "must be 'axis"),
        ('parameter = "rcm_gain"\ntimes = [1.0, 1.0]\nvalues = [1.0, 2.0]', "times must increase"),
        ('parameter = "rcm_gain"\ntimes = [0.0, 1.0]\nvalues = [1.0]', "as many values"),
    ],
)
def test_bad_sweeps_are_rejected(sweep: str, message: str) -> None:
    text = "[operator]\nwaypoints = [[180.0, 0.0, 0.5, 1.0]]\n[sweep]\n" + sweep + "\n"
    with pytest.raises(ConfigurationError, match=message):
        load_scenario(text, "bad")


def test_image_strip_is_rendered_offscreen(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from carote.errors import RenderingError
    from carote.sim import YoubotPlant, build_youbot_scene, render_configurations

    plant = YoubotPlant(build_youbot_scene((), (1.1, 0.0, 0.3), 0.002), 0.01)
    robot = plant.robot
    moved = robot.home()
    moved[1] += 0.8  # a visibly different arm pose
    try:
        images = render_configurations(plant, [robot.home(), moved], (1.1, 0.0, 0.3), 64, 48)
    except RenderingError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    assert [image.shape for image in images] == [(48, 64, 3)] * 2
    assert images[0].std() > 5.0  # not a blank frame
    assert np.abs(images[0].astype(int) - images[1].astype(int)).sum() > 0
    scenario = load_scenario(SHORT + "[render]\nframes = 4\n", "strip")
    summary = run_orbit(scenario, tmp_path, progress=False, frame_size=(64, 48))
    assert len(summary["frame_times_s"]) == 4
    assert (tmp_path / "orbit_strip" / "frames.png").stat().st_size > 1000
    with pytest.raises(RenderingError, match="too small"):
        render_configurations(plant, [robot.home()], (1.1, 0.0, 0.3), 4, 4)


@pytest.mark.parametrize("frames", ["2.5", "-1", "25", "true"])
def test_bad_frame_counts_are_rejected(frames: str) -> None:
    with pytest.raises(ConfigurationError, match="frames"):
        load_scenario(SHORT + f"[render]\nframes = {frames}\n", "bad")


#: Disturbances that corrupt the measured target position (the noise scenario's RMS bound).
MEASUREMENT_NOISE = ("localization_noise_m", "outlier_rate")
#: Disturbances of the command link (delay, jitter, drops).
LINK_TIMING = ("delay_s", "jitter_s", "drop_rate")


def _disturbed(name: str, keys: tuple[str, ...]) -> bool:
    disturbances = load_scenario(name).disturbances
    return any(float(disturbances.get(key, 0.0)) > 0.0 for key in keys)


#: Every built-in scenario whose target measurement is exact, from the registry, less those with
#: unseen obstacles (made to collide with today's controller: ``carote experiment carote``).
NOISE_FREE = tuple(
    name
    for name in sorted(SCENARIOS)
    if not _disturbed(name, MEASUREMENT_NOISE) and not load_scenario(name).unseen_obstacles
)


def test_the_noise_free_selection_leaves_out_only_the_noisy_scenarios() -> None:
    left_out = set(SCENARIOS) - set(NOISE_FREE)
    noisy = {name for name in left_out if not load_scenario(name).unseen_obstacles}
    assert "noise" in noisy
    assert all(_disturbed(name, MEASUREMENT_NOISE) for name in noisy)
    assert "delay" in NOISE_FREE  # timing disturbances alone keep the measurement exact
    assert _disturbed("delay", LINK_TIMING)
    assert not _disturbed("fig3.3", MEASUREMENT_NOISE + LINK_TIMING)


#: Summaries and applied commands of the built-in runs, shared by the claims below.
_RUNS: dict[str, tuple[dict[str, Any], np.ndarray[Any, Any], np.ndarray[Any, Any]]] = {}


def _builtin_run(name: str, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any, Any]:
    """``(summary, t, u)`` of the built-in scenario ``name`` (run once per session)."""

    if name not in _RUNS:
        out = tmp_path_factory.mktemp(f"orbit_{name}")
        summary = run_orbit(replace(load_scenario(name), frames=0), out, progress=False)
        with np.load(out / f"orbit_{name}" / "timeseries.npz") as series:
            _RUNS[name] = (summary, series["t"], series["u"])
    return _RUNS[name]


@pytest.mark.parametrize("name", NOISE_FREE)
def test_noise_free_scenarios_meet_the_orbit_bounds(
    tmp_path_factory: pytest.TempPathFactory, name: str
) -> None:
    """In MuJoCo, from the home pose: on the manifold (RCM and tip error below 5 mm for at
    least 1 s) within 3 s, then an RCM error within 1.5 cm.

    With obstacles the tip may be held back (the obstacle scenario's commanded end point lies
    inside one) and the clearance must stay positive; with a delayed, jittery or lossy link the
    run must converge once the operator holds still (the last 5 s).
    """
    scenario = load_scenario(name)
    delayed = _disturbed(name, LINK_TIMING)
    summary, t, u = _builtin_run(name, tmp_path_factory)
    if not delayed:  # no two-period limit cycle in the commands (jitter excepted)
        kinks = np.abs(u[2:] - 2.0 * u[1:-1] + u[:-2])[t[2:] > 3.5]
        assert np.count_nonzero((kinks > 0.05).any(axis=1)) <= 0.02 * len(kinks)
    assert summary["converged"]
    assert summary["convergence_time_s"] is not None
    if delayed:
        assert summary["tip_error_final_m"] < 5e-3
    else:
        assert summary["convergence_time_s"] <= 3.0
    assert summary["rcm_error_max_m"] < 1.5e-2
    if scenario.obstacles:
        assert summary["min_clearance_m"] > 0.0


@pytest.mark.parametrize("name", NOISE_FREE)
def test_noise_free_scenarios_never_pass_a_limit_on_the_plant(
    tmp_path_factory: pytest.TempPathFactory, name: str
) -> None:
    """The plant itself (servo lag and coupling included) never passes a position or a velocity
    limit by more than 1e-3 rad (rad/s), at any physics step."""
    summary, _, _ = _builtin_run(name, tmp_path_factory)
    assert summary["max_position_excess_rad"] <= 1e-3
    assert summary["max_velocity_excess_radps"] <= 1e-3
    assert summary["joint_limit_violations"] == 0
    assert summary["velocity_limit_violations"] == 0


def test_youbot_link_shapes_come_from_the_robot_description() -> None:
    from carote.control import Capsule, Sphere
    from carote.control.link_shapes import link_shapes
    from carote.robots.youbot_description import LINK_SHAPES

    shapes = link_shapes(LINK_SHAPES)
    assert [(s.frame, s.shape) for s in shapes] == [
        ("ee", Sphere(0.05)),
        ("arm_link_4", Sphere(0.05)),
        ("arm_link_3", Capsule(0.04, 0.06)),
    ]
    assert [s.placement[:3, 3].tolist() for s in shapes] == [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.065],
    ]
    assert all(np.array_equal(s.placement[:3, :3], np.eye(3)) for s in shapes)


def test_link_shape_records_are_checked() -> None:
    from carote.control.link_shapes import link_shapes
    from carote.robots.youbot_description import LinkShapeSpec

    with pytest.raises(ConfigurationError, match="unknown link shape kind 'cone'"):
        link_shapes([LinkShapeSpec("ee", "cone", (0.1,))])  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="capsule on frame 'ee' needs 2 size"):
        link_shapes([LinkShapeSpec("ee", "capsule", (0.1,))])
    with pytest.raises(InputError, match="radius"):
        link_shapes([LinkShapeSpec("ee", "sphere", (-0.1,))])


def test_the_robots_layer_does_not_import_control() -> None:
    import subprocess
    import sys

    code = (
        "import sys, carote.robots, carote.robots.youbot_description\n"
        "print(sorted(m for m in sys.modules if m.startswith('carote.control')))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"


def _combined(network: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> Any:

    scenario = load_scenario("combined")
    name = "combined_" + "_".join(f"{key}-{value}" for key, value in sorted(network.items()))
    variant = replace(scenario, name=name, network={**scenario.network, **network})
    if name not in _RUNS:
        out = tmp_path_factory.mktemp(name)
        summary = run_orbit(variant, out, progress=False)
        with np.load(out / f"orbit_{name}" / "timeseries.npz") as series:
            summary["whole_run_rcm_rms_m"] = float(np.sqrt(np.mean(series["rcm"] ** 2)))
        _RUNS[name] = (summary, np.zeros(0), np.zeros(0))
    return _RUNS[name][0]


def test_combined_course_compensation_recovers_what_the_delay_costs(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """Issue 13's combined course: with the controller at the operator and no compensation the
    round trip costs the camera its target; the delay predictor (as shipped, with the robot's
    command playout) recovers most of it (whole-run RCM RMS 54.9 -> 15.3 mm, 11.5 mm on a clean
    link), and so does robot-side control (fresh state, played-back references): both within
    1.2x the RCM RMS after convergence of the same course on a clean link.

    The uncompensated run is judged on the RCM RMS over the whole run: it converges late
    (19.9 s), so its RMS after convergence covers only the final hold."""
    raw = {"compensation": "none", "command_playout": False}
    operator = _combined(raw, tmp_path_factory)
    predicted = _combined({}, tmp_path_factory)
    robot = _combined({**raw, "architecture": "robot-side"}, tmp_path_factory)
    out = tmp_path_factory.mktemp("clean")
    clean = run_orbit(
        replace(load_scenario("combined"), name="combined_clean", disturbances={}),
        out,
        progress=False,
    )
    with np.load(out / "orbit_combined_clean" / "timeseries.npz") as series:
        clean_whole = float(np.sqrt(np.mean(series["rcm"] ** 2)))
    assert all(s["converged"] for s in (operator, predicted, robot, clean))
    # Over the whole run, the predictor takes back more than half of what the delay added.
    cost = operator["whole_run_rcm_rms_m"] - clean_whole
    assert cost > 0.005
    assert operator["whole_run_rcm_rms_m"] - predicted["whole_run_rcm_rms_m"] > 0.5 * cost
    assert predicted["whole_run_rcm_rms_m"] < 0.5 * operator["whole_run_rcm_rms_m"]
    assert predicted["rcm_error_rms_m"] < 1.2 * clean["rcm_error_rms_m"]
    assert robot["rcm_error_rms_m"] < 1.2 * clean["rcm_error_rms_m"]
    assert predicted["convergence_time_s"] < 0.5 * operator["convergence_time_s"]
    for compensated in (predicted, robot):
        assert compensated["joint_limit_violations"] <= operator["joint_limit_violations"]
        assert compensated["chatter_fraction"] < operator["chatter_fraction"]
        assert compensated["min_clearance_m"] > 0.0


@pytest.mark.xfail(
    reason="issue 13: with the trade's continuity term (scale_continuity_weight 16) the course's "
    "stretch at the edge of the reach (12.6-16 s, arm_joint_2 and arm_joint_4 at their limits) "
    "keeps the sagittal level at scale 0 and the RCM error near 15 mm: RMS 5.75 mm after "
    "convergence (4.65 mm without the term, 7.9 mm on a clean link); rcm_first gives 1.3 mm",
    strict=True,
)
def test_combined_course_meets_the_issue_13_bar(tmp_path_factory: pytest.TempPathFactory) -> None:
    summary = _combined({}, tmp_path_factory)
    assert summary["converged"]
    assert summary["rcm_error_rms_m"] <= 5e-3
    assert summary["joint_limit_violations"] == 0
    assert summary["velocity_limit_violations"] == 0
    assert summary["chatter_fraction"] <= 0.02
    assert summary["min_clearance_m"] > 0.0
