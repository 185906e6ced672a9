"""carote contact train / evaluate on a small synthetic dataset: deterministic, held out, scored."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from carote.cli import main
from carote.contact import synthetic_residual
from carote.contact.errors import ContactInputError
from carote.contact.evaluation import detect_episode
from carote.contact.model_file import load_model
from carote.contact.training import (
    TrainingSettings,
    episode_windows,
    split_episodes,
    train_contact_model,
)
from carote.datasets import dataset_episodes
from carote.datasets.manifest import MANIFEST_FORMAT_VERSION, MANIFEST_NAME
from carote.errors import CaroteError
from carote.vehicles.episode import EpisodeRecord
from carote.vehicles.episode_file import save_episode

RATE = 1000.0
SECONDS = 6.0
FAST = TrainingSettings(max_windows=400, fgm_max_iterations=4)


def _record(course: str, seed: int) -> EpisodeRecord:
    n = int(SECONDS * RATE)
    channels = [
        synthetic_residual(SECONDS, RATE, contact_rate=0.5, seed=seed * 10 + f) for f in range(4)
    ]
    residual = np.column_stack([c.residual for c in channels])
    contact = np.column_stack([c.tags > 0.5 for c in channels])
    zeros = {
        name: np.zeros((n, width))
        for name, width in (
            ("track_command_mps", 2),
            ("track_speed_mps", 2),
            ("flipper_reference_rad", 4),
            ("flipper_angle_rad", 4),
            ("flipper_rate_radps", 4),
            ("flipper_torque_nm", 4),
            ("base_position_m", 3),
            ("base_linear_velocity_mps", 3),
            ("base_angular_velocity_radps", 3),
            ("contact_normal_force_n", 4),
            ("external_torque_nm", 4),
        )
    }
    return EpisodeRecord(
        time_s=np.arange(n) / RATE,
        base_quaternion_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        contact_force_n=np.zeros((n, 4, 3)),
        contact_raw=contact,
        contact=contact,
        residual_nm=residual,
        course=course,
        seed=seed,
        dt_s=1.0 / RATE,
        **zeros,
    )


def _dataset(folder: Path, course: str, seeds: list[int]) -> None:
    folder.mkdir(parents=True)
    entries = []
    for index, seed in enumerate(seeds):
        name = f"episode_{index:05d}.npz"
        save_episode(folder / name, _record(course, seed))
        entries.append({"index": index, "seed": seed, "file": name, "status": "ok"})
    manifest = {
        "format_version": MANIFEST_FORMAT_VERSION,
        "config": {"course": {"name": course, "table": {}}},
        "episodes": entries,
    }
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest), encoding="utf-8")


@pytest.fixture(scope="module")
def collection(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("contact_data")
    _dataset(root / "bumpy", "bumpy", [1, 2, 3])
    _dataset(root / "smooth", "smooth", [4, 5, 6])
    return root


def test_split_is_grouped_by_episode_and_seeded(collection: Path) -> None:
    episodes = dataset_episodes([collection])
    train, test = split_episodes(episodes, 0.3, seed=0)
    assert len(test) == 2  # one of three per course
    assert {e.course for e in test} == {"bumpy", "smooth"}
    assert not {e.path for e in train} & {e.path for e in test}
    assert split_episodes(episodes, 0.3, seed=0) == (train, test)


def test_training_windows_use_block_means(collection: Path) -> None:
    record = dataset_episodes([collection])[0].load()
    windows, labels = episode_windows(record, FAST)
    per_flipper = (int(SECONDS * RATE) // 2 - 64) // FAST.train_hop + 1
    assert windows.shape == (4 * per_flipper, 64)
    first = record.residual_nm[: 2 * 64, 0].reshape(64, 2).mean(axis=1)
    np.testing.assert_allclose(windows[0], first, rtol=0, atol=1e-15)
    assert set(np.unique(labels)) <= {-1, 1}


def test_train_is_deterministic_and_scores_held_out_episodes(collection: Path) -> None:
    episodes = dataset_episodes([collection])
    first = train_contact_model(episodes, FAST, seed=3)
    again = train_contact_model(episodes, FAST, seed=3, evaluate=False)
    np.testing.assert_array_equal(first.model.scorer.support, again.model.scorer.support)
    assert first.model.calibration == again.model.calibration
    assert first.held_out is not None
    held = first.held_out.summary()
    assert held["episodes"] == 2
    assert held["balanced_accuracy"] > 0.6  # synthetic contacts ring above 25 Hz: learnable
    assert held["contacts"] > 0
    assert set(first.model.training["test_episodes"]) == set(first.test_episodes)


def test_cli_train_then_evaluate_prints_the_figures(
    collection: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "model.npz"
    data = str(collection)
    args = ["contact", "train", "--data", data, "--out", str(model), "--quiet", "--json"]
    assert main([*args, "--max-windows", "400"]) == 0
    trained = json.loads(capsys.readouterr().out)
    assert trained["held_out"]["episodes"] == 2
    assert (
        main(["contact", "evaluate", "--model", str(model), "--data", data, "--json", "--quiet"])
        == 0
    )
    figures = json.loads(capsys.readouterr().out)
    for key in (
        "accuracy",
        "balanced_accuracy",
        "f1",
        "roc_auc",
        "prior",
        "latency_median_s",
        "latency_p95_s",
        "false_alarms_per_min",
        "missed_contacts",
    ):
        assert key in figures
    assert figures["episodes"] == 6
    assert figures["episodes_in_training_set"] == 4
    assert 0.0 < figures["prior"] < 1.0


def test_evaluation_is_the_online_detector(collection: Path) -> None:
    """The held decision changes only where the detector evaluated."""
    episodes = dataset_episodes([collection])
    model = train_contact_model(episodes, FAST, seed=0, evaluate=False).model
    found = detect_episode(model, episodes[0].load())
    changes = np.flatnonzero(np.any(np.diff(found.contact, axis=0), axis=1)) + 1
    assert found.evaluated[changes].all()
    assert found.evaluated[found.ready]
    assert not found.evaluated[: found.ready].any()
    assert found.evaluated[found.ready :].sum() == (found.contact.shape[0] - found.ready + 1) // 2


def test_cli_refuses_bad_inputs_with_one_line(
    collection: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = [
        (["train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "m.npz")], "none"),
        (["train", "--data", str(collection), "--out", str(tmp_path / "m.txt")], ".npz"),
        (
            ["train", "--data", str(collection), "--out", str(tmp_path / "m.npz"), "--height", "0"],
            "--height: height must be an integer in 1..9",
        ),
        (["evaluate", "--model", str(tmp_path / "nope.npz"), "--data", str(collection)], "nope"),
    ]
    for args, word in cases:
        assert main(["contact", *args, "--quiet"]) == 2
        error = capsys.readouterr().err
        assert error.startswith("carote: error:")
        assert word in error
        assert "Traceback" not in error
    assert not (tmp_path / "m.npz").exists()


def test_trained_model_file_round_trips(collection: Path, tmp_path: Path) -> None:
    from carote.contact.model_file import save_model

    episodes = dataset_episodes([collection])
    model = train_contact_model(episodes, FAST, seed=0, evaluate=False).model
    path = save_model(model, tmp_path / "m.npz")
    loaded = load_model(path)
    record = episodes[1].load()
    a, b = detect_episode(model, record), detect_episode(loaded, record)
    np.testing.assert_array_equal(a.contact, b.contact)
    np.testing.assert_array_equal(a.probability, b.probability)
    with pytest.raises(CaroteError):
        load_model(tmp_path / "missing.npz")


def test_an_episode_without_residual_is_named_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import dataclasses

    _dataset(tmp_path / "data", "bumpy", [1, 2])
    broken = tmp_path / "data" / "episode_00001.npz"
    record = dataclasses.replace(_record("bumpy", 2), residual_nm=np.full((6000, 4), np.nan))
    save_episode(broken, record)
    out = tmp_path / "model.npz"
    assert main(["contact", "train", "--data", str(tmp_path / "data"), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "episode_00001.npz: residual_nm must be finite" in error
    assert not out.exists()


def _fake_extra_module() -> object:
    """A stand-in for carote.contact.extra_features: |r| and r^2 of the flipper, mean and std."""
    import types

    module = types.ModuleType("carote.contact.extra_features")
    module.EXTRA_SIGNALS = ("abs_residual", "squared_residual")  # type: ignore[attr-defined]

    def flipper_extra_signals(record: EpisodeRecord, flipper: int) -> np.ndarray:
        r = record.residual_nm[:, flipper]
        return np.column_stack([np.abs(r), r * r])

    def window_extra_features(windows: np.ndarray) -> np.ndarray:
        values = np.asarray(windows, dtype=np.float64)
        return np.stack([values.mean(1), values.std(1)], axis=2).reshape(values.shape[0], -1)

    module.flipper_extra_signals = flipper_extra_signals  # type: ignore[attr-defined]
    module.window_extra_features = window_extra_features  # type: ignore[attr-defined]
    return module


def test_extra_features_train_and_run_online(
    collection: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the extra-features module present, --extra trains on [WPD, extras]; online agrees."""
    import dataclasses
    import sys

    from carote.contact.training import episode_extra_features

    monkeypatch.setitem(sys.modules, "carote.contact.extra_features", _fake_extra_module())
    settings = dataclasses.replace(FAST, extra=True)
    episodes = dataset_episodes([collection])
    model = train_contact_model(episodes, settings, seed=0, evaluate=False).model
    assert model.features.extra_signals == ("abs_residual", "squared_residual")
    record = episodes[0].load()
    windows, _ = episode_windows(record, settings)
    extras = episode_extra_features(record, settings)
    assert extras.shape == (windows.shape[0], 4)
    from carote.contact import wavelet_packet_features

    batch = model.scorer(np.hstack([wavelet_packet_features(windows, 3), extras]))
    found = detect_episode(model, record)
    detector = model.detector(4)
    module = sys.modules["carote.contact.extra_features"]
    signals = np.stack([module.flipper_extra_signals(record, f) for f in range(4)], axis=1)
    span = model.features.span
    outputs = [detector.update(record.residual_nm[k], signals[k]) for k in range(span)]
    assert outputs[-1].evaluated
    np.testing.assert_allclose(outputs[-1].decision[0], batch[0], rtol=0, atol=1e-9)
    assert found.contact.any()


def test_extra_without_its_module_is_refused(
    collection: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "carote.contact.extra_features", None)  # import fails
    out = tmp_path / "m.npz"
    args = ["contact", "train", "--data", str(collection), "--out", str(out), "--extra"]
    assert main(args) == 2
    assert "carote.contact.extra_features" in capsys.readouterr().err
    assert not out.exists()


def test_a_negative_seed_is_refused_before_any_episode_is_read() -> None:
    with pytest.raises(ContactInputError, match=r"seed \(--seed\) must be an integer >= 0"):
        train_contact_model([], seed=-1)
