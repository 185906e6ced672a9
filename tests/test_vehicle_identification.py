"""Flipper identification: the regressor, recovery of the MJCF truth, the observer it gives, the file."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from carote.dynamics import FloatingBaseDynamics
from carote.errors import ConfigurationError
from carote.identification.errors import ModelFileError
from carote.observers import MomentumObserver
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.cad_error import cad_error_model
from carote.vehicles.flipper_base_parameters import flipper_base_parameters
from carote.vehicles.flipper_observer import flipper_observer
from carote.vehicles.flipper_regressor import FlipperRegressor
from carote.vehicles.identification import fit_flipper_wls
from carote.vehicles.identification_experiment import (
    EXTERNAL_TORQUE_FLOOR_NM,
    ExperimentViolationError,
    FlipperRecording,
    check_flipper_recording,
    flipper_excitation,
    flipper_noise,
    flipper_samples,
    record_flipper_experiment,
)
from carote.vehicles.identified_vehicle_model import (
    IdentifiedVehicleModel,
    friction_base_indices,
)
from carote.vehicles.pinocchio_model import vehicle_pinocchio_model


@pytest.fixture(scope="module")
def regressor() -> FlipperRegressor:
    return FlipperRegressor(vehicle_pinocchio_model())


@pytest.fixture(scope="module")
def clean_recording(regressor: FlipperRegressor) -> FlipperRecording:
    """A short noise-free run of the experiment (8 s: 5.5 s of samples after settling)."""
    return record_flipper_experiment(
        flipper_excitation(regressor, 3), 8.0, flipper_noise("none"), 3
    )


def test_regressor_times_parameters_is_the_flipper_rows_of_rnea(
    regressor: FlipperRegressor,
) -> None:
    model = cad_error_model()  # any parameters: the regressor depends on the kinematics only
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v, a = rng.standard_normal(model.nv), rng.standard_normal(model.nv)
        tau = pin.rnea(model, model.createData(), q, v, a)[regressor.flipper_columns]
        Y = regressor.evaluate(q, v, a)
        np.testing.assert_allclose(Y @ regressor.standard_parameters(model), tau, atol=1e-12)
    round_trip = regressor.model_with(regressor.standard_parameters(model))
    np.testing.assert_allclose(
        regressor.standard_parameters(round_trip), regressor.standard_parameters(model)
    )


def test_noise_free_identification_recovers_the_mjcf_truth(
    regressor: FlipperRegressor, clean_recording: FlipperRecording
) -> None:
    """Every identifiable combination within 1 % (or 1e-4 where the truth is 0)."""
    assert clean_recording.external_torque_max_nm == 0.0  # the flippers stayed clear
    assert clean_recording.saturated == 0.0
    base = flipper_base_parameters(regressor)
    assert base.count == 20  # 5 per flipper: inertia about the axis, 2 first moments, friction
    result = fit_flipper_wls(flipper_samples(clean_recording, regressor), base)
    truth = base.from_standard(regressor.standard_parameters())
    error = np.abs(result.base_parameters - truth)
    bound = np.where(np.abs(truth) > 1e-3, 1e-2 * np.abs(truth), 1e-4)
    failed = np.flatnonzero(error > bound)
    assert failed.size == 0, [(base.names[i], truth[i], error[i]) for i in failed]
    # the CAD-error model's combinations are off by far more than that
    wrong = base.from_standard(regressor.standard_parameters(cad_error_model()))
    assert np.max(np.abs(wrong - truth) / np.maximum(np.abs(truth), 1e-3)) > 0.2


def _residual_rms(recording: FlipperRecording, observer: MomentumObserver) -> float:
    q, v, tau = recording.q, recording.v, recording.torque_applied_nm
    observer.reset(q[0], v[0])
    residual = np.array([observer.update(q[k + 1], v[k + 1], tau[k]) for k in range(len(q) - 1)])
    settled = residual[2000:]  # after the vehicle settled on its tracks
    return float(np.sqrt(np.mean(settled**2)))


def test_identified_observer_reads_no_torque_on_a_contact_free_run(
    regressor: FlipperRegressor, clean_recording: FlipperRecording
) -> None:
    """From the CAD-error prior: its residual shrinks to near zero, the prior's stays large."""
    cad = FlipperRegressor(cad_error_model())
    base = flipper_base_parameters(cad)
    identification = record_flipper_experiment(
        flipper_excitation(cad, 5), 8.0, flipper_noise("none"), 5
    )
    friction = friction_base_indices(cad, base)
    result = fit_flipper_wls(flipper_samples(identification, cad), base, friction)
    model = IdentifiedVehicleModel("cad_error", base, result.base_parameters, result.method)
    held_out = clean_recording  # another trajectory than the identification's
    identified = _residual_rms(held_out, flipper_observer(model=model.dynamics()))
    prior = FloatingBaseDynamics(cad_error_model(), actuated=flipper_names())
    perturbed = _residual_rms(held_out, flipper_observer(model=prior))
    nominal = _residual_rms(held_out, flipper_observer())
    assert nominal < 1e-6  # the exact model on the plant's own data
    assert perturbed > 0.1
    assert identified < 0.05 * perturbed


def test_model_file_round_trip_and_bad_files(tmp_path: Path, regressor: FlipperRegressor) -> None:
    base = flipper_base_parameters(regressor)
    beta = base.from_standard(regressor.standard_parameters()) * 1.01
    model = IdentifiedVehicleModel("nominal", base, beta, "wls", completion="nearest")
    np.testing.assert_allclose(base.matrix() @ model.completed_parameters, beta, atol=1e-12)
    path = tmp_path / "m.json"
    model.save(path)
    loaded = IdentifiedVehicleModel.load(path)
    np.testing.assert_array_equal(loaded.completed_parameters, model.completed_parameters)
    document = json.loads(path.read_text())
    del document["base_parameters"]
    path.write_text(json.dumps(document))
    with pytest.raises(ModelFileError, match="key 'base_parameters': missing"):
        IdentifiedVehicleModel.load(path)
    document = json.loads(model.to_json())
    document["prior"] = "guess"
    with pytest.raises(ModelFileError, match="key 'prior': must be one of nominal, cad_error"):
        IdentifiedVehicleModel.from_json(json.dumps(document), "x.json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        IdentifiedVehicleModel.from_json("{", "x.json")
    with pytest.raises(ConfigurationError, match="--completion must be one of"):
        IdentifiedVehicleModel("nominal", base, beta, "wls", completion="magic")


def test_consistent_completion_keeps_the_drive_friction_non_negative(
    regressor: FlipperRegressor, clean_recording: FlipperRecording
) -> None:
    """Noisy readings (the default 0.25 N m) push some unbounded friction estimates below 0."""
    rng = np.random.default_rng(0)
    applied = clean_recording.torque_applied_nm
    noisy = dataclasses.replace(
        clean_recording, torque_measured_nm=applied + 0.25 * rng.standard_normal(applied.shape)
    )
    base = flipper_base_parameters(regressor)
    samples = flipper_samples(noisy, regressor)
    friction = list(friction_base_indices(regressor, base))
    assert len(friction) == 8  # viscous and Coulomb of each flipper, each a base parameter
    free = fit_flipper_wls(samples, base)
    assert np.min(free.base_parameters[friction]) < 0.0  # what the bound is for
    with pytest.raises(ConfigurationError, match="needs friction >= 0"):
        IdentifiedVehicleModel("nominal", base, free.base_parameters, "wls")
    bounded = fit_flipper_wls(samples, base, friction)
    assert np.min(bounded.base_parameters[friction]) >= 0.0
    model = IdentifiedVehicleModel("nominal", base, bounded.base_parameters, "wls")
    p = regressor.per_flipper
    drive = np.array([model.completed_parameters[i * p + p - 3 : (i + 1) * p] for i in range(4)])
    assert np.min(drive) >= -1e-9, drive  # armature, viscous, Coulomb (solver tolerance)
    np.testing.assert_allclose(
        base.matrix() @ model.completed_parameters, bounded.base_parameters, atol=1e-7
    )


def test_a_run_that_touched_the_terrain_or_saturated_is_refused(
    clean_recording: FlipperRecording,
) -> None:
    check_flipper_recording(clean_recording)  # the clean run passes
    touched = dataclasses.replace(clean_recording, external_torque_max_nm=0.4)
    with pytest.raises(ExperimentViolationError, match=r"0\.4 N m, above the floor of 0\.001 N m"):
        check_flipper_recording(touched)
    saturated = dataclasses.replace(clean_recording, saturated=0.05)
    with pytest.raises(ExperimentViolationError, match=r"validation run.*5\.00% .*limit of 1%"):
        check_flipper_recording(saturated, "validation")
    at_bound = dataclasses.replace(
        clean_recording, external_torque_max_nm=EXTERNAL_TORQUE_FLOOR_NM, saturated=0.01
    )
    check_flipper_recording(at_bound)


@pytest.mark.parametrize(
    ("key", "edit", "message"),
    [
        ("independent", lambda d: d["independent"].__setitem__(0, 1.7),
         "key 'independent': indices must be whole numbers, got 1.7"),
        ("dependent", lambda d: d["dependent"].__setitem__(0, d["independent"][0]),
         "key 'independent': with 'dependent' must list each of the 212 columns exactly once"),
        ("completed_parameters", lambda d: d["completed_parameters"].__setitem__(
            d["independent"][0], d["completed_parameters"][d["independent"][0]] + 1e-3),
         "key 'completed_parameters': do not reproduce base_parameters"),
    ],
    ids=["fractional-index", "column-twice", "not-reproducing"],
)  # fmt: skip
def test_hand_edited_model_files_are_refused(
    tmp_path: Path, regressor: FlipperRegressor, key: str, edit: Any, message: str
) -> None:
    base = flipper_base_parameters(regressor)
    beta = base.from_standard(regressor.standard_parameters())
    model = IdentifiedVehicleModel("nominal", base, beta, "wls", completion="nearest")
    document = json.loads(model.to_json())
    edit(document)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(document))
    with pytest.raises(ModelFileError, match=re.escape(f"{path}") + ".*" + re.escape(message)):
        IdentifiedVehicleModel.load(path)
    # a whole number written as a float is a whole number: read, not refused
    document = json.loads(model.to_json())
    document["independent"][0] = float(document["independent"][0])
    loaded = IdentifiedVehicleModel.from_json(json.dumps(document), "x.json")
    np.testing.assert_array_equal(loaded.base.independent, model.base.independent)
