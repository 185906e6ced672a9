"""The contact-model file: a trained detector in a small, versioned, pickle-free ``.npz``.

A model file is a zip of ``.npy`` arrays (:func:`numpy.load` reads it with ``allow_pickle=False``)
holding the RBF SVM's arrays and one JSON text, ``metadata``:

=============== ======================================================================
key             content
=============== ======================================================================
``columns``     (d,) int64, selected wavelet-packet feature indices (FGM's union of subsets)
``mean``        (d,) float64, the scaler's means of those columns
``scale``       (d,) float64, the scaler's standard deviations
``support``     (K, d) float64, support vectors (standardized space)
``coefficients`` (K,) float64, signed dual coefficients (> 0 pulls towards contact)
``metadata``    JSON text (0-d unicode array), below
=============== ======================================================================

``metadata`` holds ``format`` (``"carote-contact-model"``), ``format_version``
(:data:`FORMAT_VERSION`), ``features`` (``exponent`` N, ``height`` h, ``wavelet``, ``mode``,
``order``, ``decimation`` q, ``label_threshold``, ``extra_signals``: names of the extra signals
per flipper, empty for a residual-only model), ``rate_hz`` (recording rate the model was trained
at), ``svm`` (``intercept``, ``gamma``), ``calibration`` ([a, b] of the logistic probability),
``threshold`` (probability of a raw contact), ``debounce`` (``confirm``, ``release``: consecutive
evaluations to switch the decision on and off) and ``training`` (provenance and held-out figures; free
form). Zip entries carry a fixed date, so the same model gives the same bytes.

:func:`load_model` checks every key and raises :class:`ModelFileError` naming the file and the key
on anything missing, malformed or of another format version.
"""

from __future__ import annotations

import importlib
import io
import json
import math
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.atomic_files import write_atomic
from carote.contact.errors import ContactError
from carote.contact.online import ContactDetector, ExtraFeatureMap, RBFSVMScorer

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "ContactModel",
    "FeatureSettings",
    "ModelFileError",
    "default_model_path",
    "load_model",
    "save_model",
]

FloatArray = npt.NDArray[np.float64]

#: The ``format`` tag of a model file.
FORMAT = "carote-contact-model"
#: The version this code writes and reads.
FORMAT_VERSION = 1
#: Array entries of a model file, in the order written.
ARRAY_KEYS = ("columns", "mean", "scale", "support", "coefficients")
#: Wavelet-packet leaf orders a file may name.
ORDERS = ("natural", "frequency")
#: Module and function that turn extra-signal windows into features, for models that use them.
EXTRA_FEATURES_MODULE = "carote.contact.extra_features"
EXTRA_FEATURES_FUNCTION = "window_extra_features"
_FIXED_DATE = (1980, 1, 1, 0, 0, 0)


class ModelFileError(ContactError):
    """A contact-model file is missing, unreadable, malformed or of another format version."""


@dataclass(frozen=True)
class FeatureSettings:
    """How a model turns a residual stream into features.

    Attributes:
        exponent: N, window of L = 2^N (decimated) samples.
        height: Wavelet-packet tree height h.
        wavelet: Wavelet name.
        mode: pywt extension mode.
        order: Leaf order (``"natural"`` or ``"frequency"``).
        decimation: q, recording-rate samples averaged into one window sample.
        label_threshold: A window is labelled contact when its mean tag reaches this.
        extra_signals: Names of the extra signals per flipper (empty: residual only).
    """

    exponent: int
    height: int
    wavelet: str = "db5"
    mode: str = "symmetric"
    order: str = "natural"
    decimation: int = 1
    label_threshold: float = 0.5
    extra_signals: tuple[str, ...] = ()

    @property
    def window_length(self) -> int:
        """L = 2^N window samples."""
        return int(2**self.exponent)

    @property
    def span(self) -> int:
        """Recording-rate samples a window covers, L q."""
        return self.window_length * self.decimation


@dataclass(frozen=True)
class ContactModel:
    """A trained contact detector: feature settings, RBF SVM, calibration and threshold.

    Attributes:
        features: The feature settings.
        scorer: The RBF SVM decision.
        calibration: (a, b): probability p = 1 / (1 + exp(-(a f + b))) of decision f.
        threshold: Probability at or above which a window says contact.
        rate_hz: Recording rate of the training data [Hz].
        training: Provenance and held-out figures (JSON-compatible).
        confirm: Consecutive raw contacts (evaluations) before the decision turns on.
        release: Consecutive raw misses before it turns off.
    """

    features: FeatureSettings
    scorer: RBFSVMScorer
    calibration: tuple[float, float]
    threshold: float
    rate_hz: float
    training: Mapping[str, Any] = field(default_factory=dict)
    confirm: int = 1
    release: int = 1

    def extra_feature_map(self) -> ExtraFeatureMap | None:
        """The extra-signal feature map the model was trained with (None for residual only).

        Raises:
            ModelFileError: The model uses extra signals and this installation lacks their module.
        """
        if not self.features.extra_signals:
            return None
        try:
            module = importlib.import_module(EXTRA_FEATURES_MODULE)
        except ImportError as exc:
            raise ModelFileError(
                f"the model uses extra signals {list(self.features.extra_signals)}, which need "
                f"{EXTRA_FEATURES_MODULE} (not in this installation)"
            ) from exc
        function: ExtraFeatureMap = getattr(module, EXTRA_FEATURES_FUNCTION)
        return function

    def detector(self, n_flippers: int = 4, *, stride: int = 1) -> ContactDetector:
        """A fresh online detector for ``n_flippers`` residual channels."""
        settings = self.features
        return ContactDetector(
            self.scorer,
            exponent=settings.exponent,
            height=settings.height,
            n_flippers=n_flippers,
            wavelet=settings.wavelet,
            mode=settings.mode,
            order=settings.order,  # type: ignore[arg-type]
            decimation=settings.decimation,
            stride=stride,
            calibration=self.calibration,
            threshold=self.threshold,
            confirm=self.confirm,
            release=self.release,
            n_extra_signals=len(settings.extra_signals),
            extra_features=self.extra_feature_map(),
        )


def default_model_path() -> Path:
    """The model shipped with the package (``carote/contact/models/default.npz``)."""
    return Path(str(resources.files("carote.contact") / "models" / "default.npz"))


def _metadata(model: ContactModel) -> dict[str, Any]:
    settings = model.features
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "features": {
            "exponent": settings.exponent,
            "height": settings.height,
            "wavelet": settings.wavelet,
            "mode": settings.mode,
            "order": settings.order,
            "decimation": settings.decimation,
            "label_threshold": settings.label_threshold,
            "extra_signals": list(settings.extra_signals),
        },
        "rate_hz": model.rate_hz,
        "svm": {"intercept": model.scorer.intercept, "gamma": model.scorer.gamma},
        "calibration": list(model.calibration),
        "threshold": model.threshold,
        "debounce": {"confirm": model.confirm, "release": model.release},
        "training": dict(model.training),
    }


def model_bytes(model: ContactModel) -> bytes:
    """The file content of ``model`` (deterministic: the same model gives the same bytes)."""
    scorer = model.scorer
    arrays: dict[str, npt.NDArray[Any]] = {
        "columns": np.ascontiguousarray(scorer.columns, dtype=np.int64),
        "mean": np.ascontiguousarray(scorer.mean, dtype=np.float64),
        "scale": np.ascontiguousarray(scorer.scale, dtype=np.float64),
        "support": np.ascontiguousarray(scorer.support, dtype=np.float64),
        "coefficients": np.ascontiguousarray(scorer.coefficients, dtype=np.float64),
        "metadata": np.array(
            json.dumps(_metadata(model), indent=1, sort_keys=True, allow_nan=False)
        ),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key, array in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            with archive.open(info, "w") as stream:
                np.lib.format.write_array(stream, array, allow_pickle=False)
    return buffer.getvalue()


def save_model(model: ContactModel, path: str | Path) -> Path:
    """Write ``model`` to ``path`` atomically (a ``.npz`` suffix is required).

    Raises:
        ModelFileError: ``path`` does not end in ``.npz`` or the training notes hold NaN.
    """
    target = Path(path)
    if target.suffix != ".npz":
        raise ModelFileError(f"{target}: a model file name must end in .npz")
    try:
        data = model_bytes(model)
    except ValueError as exc:
        raise ModelFileError(f"{target}: metadata is not valid JSON ({exc})") from exc
    write_atomic(target, data)
    return target


class _Reader:
    """Typed access to a loaded file's keys, with errors naming the file and the key."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, message: str) -> ModelFileError:
        return ModelFileError(f"{self.path}: key {key!r} {message}")

    def get(self, mapping: Mapping[str, Any], key: str, prefix: str = "") -> Any:
        if not isinstance(mapping, Mapping) or key not in mapping:
            raise self.fail(prefix + key, "is missing")
        return mapping[key]

    def integer(
        self, mapping: Mapping[str, Any], key: str, low: int, high: int, prefix: str
    ) -> int:
        value = self.get(mapping, key, prefix)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(prefix + key, f"must be an integer in {low}..{high}, got {value!r}")
        return value

    def number(
        self,
        mapping: Mapping[str, Any],
        key: str,
        prefix: str = "",
        low: float = -math.inf,
        high: float = math.inf,
        open_low: bool = False,
    ) -> float:
        value = self.get(mapping, key, prefix)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = (
            ok and math.isfinite(value) and low <= value <= high and not (open_low and value <= low)
        )
        if not ok:
            bound = f"{'(' if open_low else '['}{low}, {high}]"
            raise self.fail(prefix + key, f"must be a finite number in {bound}, got {value!r}")
        return float(value)

    def text(
        self, mapping: Mapping[str, Any], key: str, prefix: str, choices: tuple[str, ...] = ()
    ) -> str:
        value = self.get(mapping, key, prefix)
        if not isinstance(value, str) or (choices and value not in choices):
            wanted = f"one of {list(choices)}" if choices else "a string"
            raise self.fail(prefix + key, f"must be {wanted}, got {value!r}")
        return value


def _open_arrays(path: Path) -> dict[str, npt.NDArray[Any]]:
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path}: not a readable model file (not a .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            if not hasattr(archive, "files"):
                raise ModelFileError(f"{path}: not a model file (a single .npy array, not a .npz)")
            return {key: archive[key] for key in archive.files}
    except ModelFileError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelFileError(
            f"{path}: not a readable model file (.npz without pickles): {exc}"
        ) from exc


def load_model(path: str | Path | None = None) -> ContactModel:
    """Read a model file (default: the shipped model) and check every key.

    Raises:
        ModelFileError: The file is missing, not an ``.npz``, of another format or version, or a
            key is missing or out of range (the message names the file and the key).
    """
    source = default_model_path() if path is None else Path(path)
    arrays = _open_arrays(source)
    read = _Reader(source)
    if "metadata" not in arrays:
        raise read.fail("metadata", "is missing")
    text = arrays["metadata"]
    if text.dtype.kind != "U" or text.size != 1:
        raise read.fail(
            "metadata", f"must be one JSON text, got dtype {text.dtype}, {text.size} items"
        )
    try:
        metadata = json.loads(str(text.reshape(-1)[0]))
    except (json.JSONDecodeError, ValueError) as exc:
        raise read.fail("metadata", f"is not JSON text: {exc}") from exc
    if not isinstance(metadata, dict):
        raise read.fail("metadata", "must be a JSON object")
    if metadata.get("format") != FORMAT:
        raise read.fail("format", f"must be {FORMAT!r}, got {metadata.get('format')!r}")
    version = read.get(metadata, "format_version")
    if version != FORMAT_VERSION:
        raise read.fail(
            "format_version",
            f"is {version!r}; this carote reads version {FORMAT_VERSION} (retrain the model with "
            "`carote contact train`)",
        )
    features = read.get(metadata, "features")
    p = "features."
    extra = read.get(features, "extra_signals", p)
    if not isinstance(extra, list) or not all(isinstance(name, str) for name in extra):
        raise read.fail(p + "extra_signals", f"must be a list of names, got {extra!r}")
    settings = FeatureSettings(
        exponent=read.integer(features, "exponent", 1, 12, p),
        height=read.integer(features, "height", 1, 12, p),
        wavelet=read.text(features, "wavelet", p),
        mode=read.text(features, "mode", p),
        order=read.text(features, "order", p, ORDERS),
        decimation=read.integer(features, "decimation", 1, 1024, p),
        label_threshold=read.number(features, "label_threshold", p, 0.0, 1.0),
        extra_signals=tuple(extra),
    )
    svm = read.get(metadata, "svm")
    calibration = read.get(metadata, "calibration")
    if (
        not isinstance(calibration, list)
        or len(calibration) != 2
        or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in calibration)
    ):
        raise read.fail("calibration", f"must be two finite numbers [a, b], got {calibration!r}")
    for key in ARRAY_KEYS:
        if key not in arrays:
            raise read.fail(key, "is missing")
        if arrays[key].dtype.kind not in "iuf" or not np.isfinite(arrays[key]).all():
            raise read.fail(key, f"must hold finite numbers, got dtype {arrays[key].dtype}")
    try:
        scorer = RBFSVMScorer.from_arrays(
            arrays["columns"],
            arrays["mean"],
            arrays["scale"],
            arrays["support"],
            arrays["coefficients"],
            read.number(svm, "intercept", "svm."),
            read.number(svm, "gamma", "svm.", 0.0, open_low=True),
        )
    except ContactError as exc:
        if isinstance(exc, ModelFileError):
            raise
        raise ModelFileError(f"{source}: keys {list(ARRAY_KEYS)} disagree: {exc}") from exc
    training = metadata.get("training", {})
    debounce = read.get(metadata, "debounce")
    model = ContactModel(
        features=settings,
        scorer=scorer,
        calibration=(float(calibration[0]), float(calibration[1])),
        threshold=read.number(metadata, "threshold", "", 0.0, 1.0, open_low=True),
        rate_hz=read.number(metadata, "rate_hz", "", 0.0, open_low=True),
        training=training if isinstance(training, dict) else {},
        confirm=read.integer(debounce, "confirm", 1, 10_000, "debounce."),
        release=read.integer(debounce, "release", 1, 10_000, "debounce."),
    )
    if not model.threshold < 1.0:
        raise read.fail("threshold", f"must be in (0, 1), got {model.threshold}")
    try:
        model.detector(1)  # the feature count must fit the columns
    except ModelFileError:
        raise
    except (ContactError, ValueError) as exc:
        raise ModelFileError(
            f"{source}: keys 'features' and 'columns' do not make a detector: {exc}"
        ) from exc
    return model
