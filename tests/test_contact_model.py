"""The contact-model file: a loaded model decides as the trained one; bad files are named."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from carote.contact import (
    ContactModel,
    FeatureSettings,
    ModelFileError,
    RBFSVMScorer,
    block_mean,
    fgm_rbf_svm,
    load_model,
    save_model,
    synthetic_residual,
    wavelet_packet_features,
    window_residual,
)
from carote.contact.model_file import FORMAT_VERSION, default_model_path, model_bytes
from carote.errors import CaroteError

SETTINGS = FeatureSettings(exponent=6, height=3, decimation=2)


@pytest.fixture(scope="module")
def model() -> ContactModel:
    episode = synthetic_residual(40.0, 500.0, seed=0)
    windows = window_residual(block_mean(episode.residual, 2), episode.tags[::2], 6, hop=16)
    features = wavelet_packet_features(windows.windows, 3)
    pipeline = fgm_rbf_svm(8, 0.1, gamma=1.0 / 30.0).fit(features, windows.labels)
    return ContactModel(
        features=SETTINGS,
        scorer=RBFSVMScorer(pipeline),
        calibration=(1.7, -0.3),
        threshold=0.4,
        rate_hz=500.0,
        training={"note": "synthetic"},
        confirm=2,
        release=3,
    )


def _decisions(model: ContactModel, residual: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    detector = model.detector(2)
    outputs = [detector.update(pair) for pair in residual]
    return (
        np.array([o.probability for o in outputs]),
        np.array([o.contact for o in outputs]),
    )


def test_loaded_model_decides_exactly_as_saved(model: ContactModel, tmp_path: Path) -> None:
    path = save_model(model, tmp_path / "model.npz")
    loaded = load_model(path)
    assert loaded.features == model.features
    assert (loaded.calibration, loaded.threshold, loaded.rate_hz) == (
        model.calibration,
        model.threshold,
        model.rate_hz,
    )
    assert (loaded.confirm, loaded.release) == (2, 3)
    assert loaded.training == {"note": "synthetic"}
    signal = synthetic_residual(6.0, 500.0, seed=5).residual
    residual = np.column_stack([signal, signal[::-1]])
    p_saved, c_saved = _decisions(model, residual)
    p_loaded, c_loaded = _decisions(loaded, residual)
    np.testing.assert_array_equal(p_loaded, p_saved)
    np.testing.assert_array_equal(c_loaded, c_saved)
    assert c_saved.any()
    assert not c_saved.all()


def test_file_is_deterministic_and_pickle_free(model: ContactModel, tmp_path: Path) -> None:
    assert model_bytes(model) == model_bytes(model)
    path = save_model(model, tmp_path / "model.npz")
    with np.load(path, allow_pickle=False) as archive:
        assert set(archive.files) == {
            "columns",
            "mean",
            "scale",
            "support",
            "coefficients",
            "metadata",
        }
        metadata = json.loads(str(archive["metadata"].reshape(-1)[0]))
    assert metadata["format_version"] == FORMAT_VERSION
    assert metadata["features"]["exponent"] == 6


def _rewrite(
    source: Path,
    target: Path,
    *,
    drop: str | None = None,
    metadata: dict[str, object] | None = None,
) -> Path:
    buffer = io.BytesIO()
    with np.load(source, allow_pickle=False) as archive, zipfile.ZipFile(buffer, "w") as out:
        for key in archive.files:
            if key == drop:
                continue
            array = archive[key]
            if key == "metadata" and metadata is not None:
                array = np.array(json.dumps(metadata))
            with out.open(f"{key}.npy", "w") as stream:
                np.lib.format.write_array(stream, array, allow_pickle=False)
    target.write_bytes(buffer.getvalue())
    return target


def _metadata(path: Path) -> dict[str, object]:
    with np.load(path, allow_pickle=False) as archive:
        loaded: dict[str, object] = json.loads(str(archive["metadata"].reshape(-1)[0]))
    return loaded


def test_bad_files_name_the_file_and_the_key(model: ContactModel, tmp_path: Path) -> None:
    good = save_model(model, tmp_path / "good.npz")
    with pytest.raises(ModelFileError, match=r"absent\.npz: no such model file"):
        load_model(tmp_path / "absent.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ModelFileError, match=r"text\.npz: not a readable model file"):
        load_model(tmp_path / "text.npz")
    with pytest.raises(ModelFileError, match=r"nosupport\.npz: key 'support' is missing"):
        load_model(_rewrite(good, tmp_path / "nosupport.npz", drop="support"))
    newer = {**_metadata(good), "format_version": FORMAT_VERSION + 1}
    with pytest.raises(ModelFileError, match=r"newer\.npz: key 'format_version' is 2"):
        load_model(_rewrite(good, tmp_path / "newer.npz", metadata=newer))
    features = dict(_metadata(good)["features"])  # type: ignore[call-overload]
    features["exponent"] = 40
    wide = {**_metadata(good), "features": features}
    with pytest.raises(ModelFileError, match=r"key 'features\.exponent' must be an integer in"):
        load_model(_rewrite(good, tmp_path / "wide.npz", metadata=wide))
    del features["exponent"]
    with pytest.raises(ModelFileError, match=r"key 'features\.exponent' is missing"):
        load_model(_rewrite(good, tmp_path / "gone.npz", metadata={**wide, "features": features}))
    other = {**_metadata(good), "format": "something-else"}
    with pytest.raises(ModelFileError, match=r"key 'format' must be 'carote-contact-model'"):
        load_model(_rewrite(good, tmp_path / "other.npz", metadata=other))
    gamma = {**_metadata(good), "svm": {"intercept": 0.0, "gamma": -1.0}}
    with pytest.raises(ModelFileError, match=r"key 'svm\.gamma' must be a finite number"):
        load_model(_rewrite(good, tmp_path / "gamma.npz", metadata=gamma))
    with pytest.raises(ModelFileError, match=r"must end in \.npz"):
        save_model(model, tmp_path / "model.bin")
    assert issubclass(ModelFileError, CaroteError)


def test_extra_signal_models_need_their_feature_module(model: ContactModel) -> None:
    import dataclasses
    import importlib.util

    extra = dataclasses.replace(
        model, features=dataclasses.replace(SETTINGS, extra_signals=("flipper_angle_rad",))
    )
    if importlib.util.find_spec("carote.contact.extra_features") is None:
        with pytest.raises(ModelFileError, match="extra_features"):
            extra.detector(1)
    else:  # merged: the detector buffers one extra signal per flipper
        assert extra.detector(1).n_extra_signals == 1


def test_shipped_model_loads_and_runs() -> None:
    path = default_model_path()
    assert path.is_file()
    shipped = load_model()
    assert shipped.rate_hz == 1000.0
    assert not shipped.features.extra_signals  # residual features only
    assert shipped.training["held_out"]["balanced_accuracy"] > 0.5
    detector = shipped.detector(4)
    rng = np.random.default_rng(0)
    quiet = [detector.update(rng.normal(scale=0.05, size=4)) for _ in range(2000)]
    assert quiet[-1].ready
    assert 0.0 <= quiet[-1].probability.min() <= quiet[-1].probability.max() <= 1.0
    assert not quiet[-1].contact.any()  # small noise on every flipper: no contact
