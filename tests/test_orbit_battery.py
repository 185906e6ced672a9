"""The random orbit battery (issue 13, section 4): generator, files, runner, resume."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from carote.cli import main
from carote.errors import CaroteError
from carote.experiments import orbit_battery
from carote.experiments.orbit import parse_scenario
from carote.experiments.orbit_battery import (
    BatteryOptions,
    check_battery_arguments,
    random_orbit_scenario,
    run_orbit_battery,
    scenario_toml,
)


def _check_ranges(data: dict[str, Any]) -> None:
    disturbances = data["disturbances"]
    assert 0.0 <= disturbances["localization_noise_m"] <= 0.005
    assert 0.0 <= disturbances["outlier_rate"] <= 0.02
    assert 0.0 <= disturbances["delay_s"] <= 0.2
    assert 0.0 <= disturbances["jitter_s"] <= min(0.02, disturbances["delay_s"])
    assert 0.0 <= disturbances["drop_rate"] <= 0.1
    assert len(data.get("obstacles", [])) <= 3
    assert data["network"]["architecture"] in ("robot-side", "operator-side")
    for longitude, latitude, radius, duration in data["operator"]["waypoints"]:
        assert 120.0 <= longitude <= 240.0
        assert -80.0 <= latitude <= 80.0
        assert 0.2 <= radius <= 1.5
        assert duration > 0.0


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), index=st.integers(0, 9999))
def test_every_generated_file_validates(seed: int, index: int) -> None:
    data = random_orbit_scenario(seed, index)
    _check_ranges(data)
    text = scenario_toml(data, "a comment\non two lines")
    assert tomllib.loads(text) == data  # the file holds exactly the generated tables
    scenario = parse_scenario(text, "generated", "generated.toml")  # the schema's full checks
    assert len(scenario.obstacles) == len(data.get("obstacles", []))


def test_generator_is_deterministic_and_independent_of_the_battery_size() -> None:
    assert random_orbit_scenario(5, 3) == random_orbit_scenario(5, 3)
    assert random_orbit_scenario(5, 3) != random_orbit_scenario(5, 4)
    assert random_orbit_scenario(5, 3) != random_orbit_scenario(6, 3)


def test_generator_covers_both_architectures_obstacles_and_the_whole_range() -> None:
    drawn = [random_orbit_scenario(11, k) for k in range(40)]
    assert {d["network"]["architecture"] for d in drawn} == {"robot-side", "operator-side"}
    assert {len(d.get("obstacles", [])) for d in drawn} == {0, 1, 2, 3}
    kinds = {o["type"] for d in drawn for o in d.get("obstacles", [])}
    assert kinds == {"box", "sphere", "cylinder"}
    radii = [w[2] for d in drawn for w in d["operator"]["waypoints"]]
    assert min(radii) < 0.4
    assert max(radii) > 0.9


@pytest.mark.parametrize(("count", "seed"), [(0, 0), (-1, 0), (100001, 0), (3, -1), (True, 0)])
def test_battery_arguments_are_checked(count: int, seed: int) -> None:
    with pytest.raises(CaroteError, match=r"--random|--seed"):
        check_battery_arguments(count, seed)


def test_cli_refuses_a_bad_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["experiment", "orbit", "--random", "0", "--out", str(tmp_path / "b")])
    assert code != 0
    assert "--random must lie in [1, 100000], got 0" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def _lines(folder: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (folder / "runs.jsonl").read_text().splitlines()]


def test_battery_end_to_end_and_resume(tmp_path: Path) -> None:
    folder = tmp_path / "battery"
    options = BatteryOptions(progress=False)
    first = run_orbit_battery(2, 3, folder, options)
    assert first["finished"] == 2
    assert not first["interrupted"]
    lines = _lines(folder)
    assert [r["scenario"] for r in lines] == ["random-3-0000", "random-3-0001"]
    for record in lines:
        assert Path(record["file"]).is_file()  # the worst run can be re-run from its file
        assert set(record["bar"]) >= {"joint_limit_violations", "chatter_fraction", "nan"}
        assert isinstance(record["reachable"], bool)
    aggregate = json.loads((folder / "aggregate.json").read_text())
    assert aggregate["finished"] == 2
    assert aggregate["worst"]["chatter_fraction"]["file"] in {r["file"] for r in lines}
    # A third run joins; the first two are not run again (their lines stay as they were).
    second = run_orbit_battery(3, 3, folder, options)
    assert second["finished"] == 3
    again = _lines(folder)
    assert again[:2] == lines
    assert again[2]["scenario"] == "random-3-0002"
    # A line cut short by a crash is ignored and its run done again.
    text = (folder / "runs.jsonl").read_text().splitlines()
    (folder / "runs.jsonl").write_text("\n".join(text[:2]) + "\n" + text[2][:20])
    third = run_orbit_battery(3, 3, folder, options)
    assert third["finished"] == 3
    kept = [
        json.loads(line)
        for line in (folder / "runs.jsonl").read_text().splitlines()
        if line.endswith("}")
    ]
    assert [r["scenario"] for r in kept] == ["random-3-0000", "random-3-0001", "random-3-0002"]


def test_interrupted_battery_keeps_finished_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted_run(*args: Any, **kwargs: Any) -> dict[str, Any]:
        return {"interrupted": True, "interrupted_by": "SIGINT"}

    monkeypatch.setattr("carote.experiments.orbit.run_orbit", interrupted_run)
    folder = tmp_path / "battery"
    result = orbit_battery.run_orbit_battery(4, 0, folder, BatteryOptions(progress=False))
    assert result["interrupted"]
    assert result["interrupted_by"] == "SIGINT"
    assert result["finished"] == 0
    assert not (folder / "runs.jsonl").exists()  # the interrupted run is not counted as done
    assert json.loads((folder / "aggregate.json").read_text())["interrupted"]


def test_a_held_unreachable_command_stops_the_self_motion(tmp_path: Path) -> None:
    """Battery 2026, scenario 17 (robot-side, an obstacle in the way): the command is found
    unreachable and held. While held, the self-motion's manipulability term used to move the
    arm on in its null space at 2.7 % of the rate limits (``hold_rate_fraction`` 0.027): the
    robot now holds still, and its manipulability stops changing."""
    import numpy as np

    from carote.experiments.orbit import load_scenario, run_orbit
    from carote.robots import youbot

    text = orbit_battery.scenario_toml(orbit_battery.random_orbit_scenario(2026, 17))
    scenario = load_scenario(text, "held")
    run_orbit(scenario, tmp_path, progress=False, plot=False)
    with np.load(tmp_path / "orbit_held" / "timeseries.npz") as series:
        t, u, w = series["t"], series["u"], series["w"]
    last = t >= t[-1] - 1.0
    rate = np.sqrt(np.mean((u[last] / youbot().velocity_limit) ** 2, axis=0))
    assert rate.max() <= orbit_battery.HOLD_RATE_FRACTION
    assert abs(w[last][-1] - w[last][0]) < 1e-3
