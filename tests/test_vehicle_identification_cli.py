"""``carote contact identify`` and ``carote contact dataset --observer-model``: runs and bad input."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from carote.cli import main
from carote.errors import ConfigurationError
from carote.vehicles import identification
from carote.vehicles.episode_file import load_episode
from carote.vehicles.flipper_base_parameters import flipper_base_parameters
from carote.vehicles.flipper_regressor import FlipperRegressor
from carote.vehicles.identified_vehicle_model import IdentifiedVehicleModel
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model
from tests.cli_bad_input import BadInput, check_refused

DATASET = ("contact", "dataset", "--course", "flat", "--episodes", "1", "--out", "{tmp}/out")
IDENTIFY = ("contact", "identify", "--out", "{tmp}/out")
CASES = [
    BadInput("short-duration", (*IDENTIFY, "--duration", "1"), "--duration must lie in [5, 600] s"),
    BadInput("negative-seed", (*IDENTIFY, "--seed", "-2"), "--seed must be an integer >= 0"),
    BadInput("unknown-noise", (*IDENTIFY, "--noise", "loud"),
             "--noise must be one of none, default, high, got 'loud'"),
    BadInput("unknown-prior", (*IDENTIFY, "--prior", "guess"),
             "--prior must be one of nominal, cad_error, got 'guess'"),
    BadInput("unknown-completion", (*IDENTIFY, "--completion", "magic"),
             "--completion must be one of consistent, nearest"),
    BadInput("out-is-a-file", ("contact", "identify", "--out", "{tmp}/file"),
             "exists and is not a folder", files={"file": "x"}),
    BadInput("out-inside-a-file", ("contact", "identify", "--out", "{tmp}/file/sub/dir"),
             "lies inside", files={"file": "x"}),
    BadInput("missing-model-file", (*DATASET, "--observer-model", "{tmp}/none.json"),
             "--observer-model must be nominal, cad_error or a vehicle_model.json file, got "),
    BadInput("model-file-unknown-word", (*DATASET, "--observer-model", "foo"),
             "--observer-model must be nominal, cad_error or a vehicle_model.json file, got "
             "'foo' (no such file)"),
    BadInput("model-file-empty", (*DATASET, "--observer-model", ""),
             "a vehicle_model.json file, got '' (no such file)"),
    BadInput("model-file-is-a-folder", (*DATASET, "--observer-model", "{tmp}"),
             "(not a file)"),
    BadInput("model-file-not-json", (*DATASET, "--observer-model", "{tmp}/m.json"),
             "m.json': not valid JSON", files={"m.json": "{"}),
    BadInput("model-file-key", (*DATASET, "--observer-model", "{tmp}/m.json"),
             "key 'format': missing", files={"m.json": "{}"}),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[case.id for case in CASES])
def test_bad_input_is_one_line_and_writes_nothing(
    case: BadInput, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    check_refused(case, tmp_path, capsys)
    assert not (tmp_path / "out").exists()


def test_identify_without_cvxpy_is_refused_before_the_simulation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = importlib.util.find_spec

    def no_cvxpy(name: str, *args: Any) -> Any:
        return None if name == "cvxpy" else real(name, *args)

    def no_simulation(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the experiment ran")

    monkeypatch.setattr(importlib.util, "find_spec", no_cvxpy)
    monkeypatch.setattr(identification, "record_flipper_experiment", no_simulation)
    case = BadInput("no-cvxpy", IDENTIFY, "--completion consistent needs cvxpy")
    check_refused(case, tmp_path, capsys)
    assert not (tmp_path / "out").exists()


def test_short_runs_name_both_durations_and_bounds() -> None:
    with pytest.raises(ConfigurationError, match=r"duration_s >= 5 s \(--duration\) and the "
                       r"validation run validation_s >= 3 s, got duration_s=40.0 and "
                       r"validation_s=1.0"):  # fmt: skip
        identification.identify_flipper_dynamics(40.0, validation_s=1.0)
    with pytest.raises(ConfigurationError, match=r"got duration_s=2 and validation_s=20.0"):
        identification.identify_flipper_dynamics(2)


def test_identify_writes_a_model_the_dataset_reads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ident"
    argv = ["contact", "identify", "--out", str(out), "--duration", "5", "--noise", "none",
            "--completion", "nearest", "--json"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "identification.json").read_text())
    assert summary["base_parameter_count"] == 20
    assert summary["external_torque_max_nm"] == 0.0
    assert summary["saturated_share"] == 0.0
    assert max(summary["validation_rms_nm"]) < 0.01  # noise-free data, exact prior
    IdentifiedVehicleModel.load(out / "vehicle_model.json")


def _dataset(tmp_path: Path, name: str, model: str) -> tuple[dict[str, object], np.ndarray]:
    out = tmp_path / name
    argv = ["contact", "dataset", "--course", "flat", "--episodes", "1", "--seed", "2",
            "--duration", "0.3", "--workers", "0", "--quiet", "--out", str(out),
            "--observer-model", model]  # fmt: skip
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    record = load_episode(out / "episode_00000.parquet")
    return manifest["config"]["observer"], record.residual_nm


def test_observer_model_round_trips_into_the_manifest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    regressor = FlipperRegressor(vehicle_pinocchio_model())
    base = flipper_base_parameters(regressor)
    truth = base.from_standard(regressor.standard_parameters())
    model = IdentifiedVehicleModel("nominal", base, truth, "wls", completion="nearest")
    path = tmp_path / "vehicle_model.json"
    model.save(path)
    nominal, r_nominal = _dataset(tmp_path, "nominal", "nominal")
    assert nominal == {"gain_per_s": 50.0, "reading": "floating_base"}  # as before the option
    cad, r_cad = _dataset(tmp_path, "cad", "cad_error")
    assert cad == {"gain_per_s": 50.0, "reading": "floating_base", "model": "cad_error"}
    identified, r_identified = _dataset(tmp_path, "identified", str(path))
    assert identified == {
        "gain_per_s": 50.0,
        "reading": "floating_base",
        "model": "identified",
        "model_file": str(path),
        "model_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),  # what sha256sum prints
    }
    capsys.readouterr()
    # the truth's base parameters completed from the truth: the nominal residual, to rounding
    np.testing.assert_allclose(r_identified, r_nominal, atol=1e-6)
    assert np.max(np.abs(r_cad - r_nominal)) > 0.05


def test_an_identified_dataset_resumes_from_another_folder_with_a_relative_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The manifest compares the file's hash, not the path as typed; the hash is sha256sum's."""
    regressor = FlipperRegressor(vehicle_pinocchio_model())
    base = flipper_base_parameters(regressor)
    truth = base.from_standard(regressor.standard_parameters())
    model = IdentifiedVehicleModel("nominal", base, truth, "wls", completion="nearest")
    (tmp_path / "a" / "models").mkdir(parents=True)
    (tmp_path / "b").mkdir()
    path = tmp_path / "a" / "models" / "vehicle_model.json"
    path.write_text(model.to_json().replace("\n", "\r\n") + "\n")  # not json.dumps's own text
    out = str(tmp_path / "data")

    def run(episodes: int, model_file: str) -> dict[str, Any]:
        argv = ["contact", "dataset", "--course", "flat", "--episodes", str(episodes), "--seed",
                "2", "--duration", "0.3", "--workers", "0", "--quiet", "--json", "--out", out,
                "--observer-model", model_file]  # fmt: skip
        assert main(argv) == 0
        summary: dict[str, Any] = json.loads(capsys.readouterr().out)
        return summary

    monkeypatch.chdir(tmp_path / "a")
    assert run(1, "models/vehicle_model.json")["ran"] == 1
    monkeypatch.chdir(tmp_path / "b")
    resumed = run(2, "../a/models/vehicle_model.json")
    assert (resumed["skipped"], resumed["ran"]) == (1, 1)
    observer = json.loads((tmp_path / "data" / "manifest.json").read_text())["config"]["observer"]
    assert observer["model_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert observer["model_file"] == "models/vehicle_model.json"  # as first given: information
    path.write_text(model.to_json())  # the same model, other bytes: another file, refused
    argv = ["contact", "dataset", "--course", "flat", "--episodes", "2", "--seed", "2",
            "--duration", "0.3", "--workers", "0", "--quiet", "--out", out,
            "--observer-model", "../a/models/vehicle_model.json"]  # fmt: skip
    assert main(argv) == 2
    assert "config key 'observer'" in capsys.readouterr().err
