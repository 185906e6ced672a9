r"""Online contact detector: one residual sample per flipper per call (issue 12, section 5).

Each call brings one residual sample per flipper at the recording rate (and, for a model that
uses them, one sample of each extra signal: flipper angle and rate, base roll and pitch rates,
track speed). With a decimation factor q the detector averages q consecutive samples into one
(a causal boxcar, :func:`block_mean`, so the online and the batched features agree bit for bit)
and keeps the last L = 2^N averaged samples per flipper in a ring buffer stored twice over
(sample k at positions k mod L and k mod L + L), so the current window is always one contiguous
slice. When a new averaged sample completes a window (every q calls, or every q ``stride`` calls)
it scores the F windows with the classifier; between evaluations it repeats the last answer.

The wavelet-packet transform is linear in the window (the symmetric extension too), so its matrix
:math:`W` (n_features x L) is computed once, by decomposing the L unit impulses, and the features
of a window x are :math:`W x`; with a selector in front, only the selected rows of W are kept and
the scaler is folded in (:meth:`RBFSVMScorer.window_scorer`).

A fitted ``Pipeline`` of (feature selector, ``StandardScaler``, RBF ``SVC`` with a numeric gamma) is
evaluated with NumPy directly (:class:`RBFSVMScorer`), which avoids scikit-learn's per-call input
validation; any other fitted classifier is called through ``decision_function``. The probability
is a logistic of the decision value, :math:`p = 1 / (1 + e^{-(a f + b)})`, with (a, b) fitted on
held-out windows by :func:`calibrate_logistic` (a = 1, b = 0 when uncalibrated).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.linear_model import LogisticRegression  # type: ignore[import-untyped]
from sklearn.preprocessing import StandardScaler  # type: ignore[import-untyped]
from sklearn.svm import SVC  # type: ignore[import-untyped]

from carote.contact.errors import ContactInputError
from carote.contact.wavelet_packets import wavelet_packet_features, wavelet_packet_layout
from carote.contact.wavelet_tree import LeafOrder

__all__ = [
    "ContactDetector",
    "DetectorOutput",
    "ExtraFeatureMap",
    "RBFSVMScorer",
    "block_mean",
    "calibrate_logistic",
]

FloatArray = npt.NDArray[np.float64]
#: Extra-signal windows (F, S, E) (S samples at the recording rate, E signals) -> (F, k) features.
ExtraFeatureMap = Callable[[FloatArray], FloatArray]


def block_mean(signal: npt.ArrayLike, decimation: int) -> FloatArray:
    """Means of consecutive blocks of ``decimation`` samples along axis 0 (a trailing part is cut).

    The sum runs block position by position (x[0::q] + x[1::q] + ...), the order the online
    detector accumulates in, so both give the same floating-point values.

    Args:
        signal: (T, ...) samples at the recording rate.
        decimation: Block length q >= 1.

    Returns:
        (T // q, ...) block means.
    """
    values = np.asarray(signal, dtype=np.float64)
    q = int(decimation)
    if q < 1:
        raise ContactInputError(f"decimation must be >= 1, got {decimation}")
    count = values.shape[0] // q
    if q == 1:
        return values[:count].copy()
    total = values[0 : count * q : q].copy()
    for offset in range(1, q):
        total += values[offset : count * q : q]
    result: FloatArray = total / q
    return result


@dataclass(frozen=True)
class DetectorOutput:
    """One call's answer.

    Attributes:
        probability: (F,) contact probability per flipper (0.5 before the first full window).
        contact: (F,) decision per flipper: ``probability >= threshold``, debounced by the
            detector's ``confirm`` / ``release`` counts when they exceed 1.
        decision: (F,) classifier decision value per flipper (0 before the first full window).
        ready: Whether a full window has been seen.
        evaluated: Whether the classifier ran on this call (else the last answer is repeated).
    """

    probability: FloatArray
    contact: npt.NDArray[np.bool_]
    decision: FloatArray
    ready: bool
    evaluated: bool


class RBFSVMScorer:
    r"""Decision of a fitted (selector, StandardScaler, RBF SVC) pipeline, in NumPy.

    .. math:: f(x) = \sum_k \beta_k \exp(-\gamma \|s_k - z\|^2) + b,
              \quad z = (x_{I} - m) / \sigma

    with I the selected columns, (m, sigma) the scaler's statistics, s_k the support vectors and
    beta_k their signed dual coefficients (f > 0 means ``classes_[1]``).
    """

    columns: npt.NDArray[np.int64]
    mean: FloatArray
    scale: FloatArray
    support: FloatArray
    coefficients: FloatArray
    intercept: float
    gamma: float

    def __init__(self, pipeline: Any) -> None:
        """Extract the arrays; raise :class:`ContactInputError` if the pipeline has another shape."""
        steps = getattr(pipeline, "steps", None)
        if steps is None or len(steps) != 3:
            raise ContactInputError("RBFSVMScorer needs a 3-step Pipeline (selector, scaler, SVC)")
        selector, scaler, svm = (step for _, step in steps)
        if not isinstance(scaler, StandardScaler) or not isinstance(svm, SVC):
            raise ContactInputError("the pipeline's steps 2 and 3 must be StandardScaler and SVC")
        if svm.kernel != "rbf" or not isinstance(svm.gamma, (int, float)) or len(svm.classes_) != 2:
            raise ContactInputError(
                "RBFSVMScorer needs a binary SVC with kernel='rbf' and a numeric gamma, got "
                f"kernel={svm.kernel!r}, gamma={svm.gamma!r}"
            )
        columns = np.asarray(selector.get_support(indices=True), dtype=np.int64)
        self._set(
            columns,
            np.broadcast_to(scaler.mean_ if scaler.with_mean else 0.0, columns.shape),
            np.broadcast_to(scaler.scale_ if scaler.with_std else 1.0, columns.shape),
            svm.support_vectors_,
            svm.dual_coef_[0],
            float(svm.intercept_[0]),
            float(svm.gamma),
        )

    @classmethod
    def from_arrays(
        cls,
        columns: npt.ArrayLike,
        mean: npt.ArrayLike,
        scale: npt.ArrayLike,
        support: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        intercept: float,
        gamma: float,
    ) -> RBFSVMScorer:
        """A scorer from its arrays (as a model file stores them).

        Args:
            columns: (d,) selected feature indices.
            mean: (d,) scaler means of the selected columns.
            scale: (d,) scaler standard deviations (> 0).
            support: (K, d) support vectors (scaled space).
            coefficients: (K,) signed dual coefficients.
            intercept: Decision offset b.
            gamma: RBF width gamma > 0.

        Raises:
            ContactInputError: Inconsistent shapes or values.
        """
        scorer = cls.__new__(cls)
        scorer._set(columns, mean, scale, support, coefficients, intercept, gamma)
        return scorer

    def _set(
        self,
        columns: npt.ArrayLike,
        mean: npt.ArrayLike,
        scale: npt.ArrayLike,
        support: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        intercept: float,
        gamma: float,
    ) -> None:
        self.columns = np.asarray(columns, dtype=np.int64).reshape(-1)
        d = self.columns.size
        self.mean = np.asarray(mean, dtype=np.float64).reshape(-1).copy()
        self.scale = np.asarray(scale, dtype=np.float64).reshape(-1).copy()
        self.support = np.ascontiguousarray(support, dtype=np.float64)  # (K, d)
        self.coefficients = np.asarray(coefficients, dtype=np.float64).reshape(-1).copy()  # (K,)
        self.intercept = float(intercept)
        self.gamma = float(gamma)
        if (
            d == 0
            or self.mean.shape != (d,)
            or self.scale.shape != (d,)
            or self.support.ndim != 2
            or self.support.shape[1] != d
            or self.coefficients.shape != (self.support.shape[0],)
        ):
            raise ContactInputError(
                f"RBF SVM arrays disagree: {d} columns, mean {self.mean.shape}, scale "
                f"{self.scale.shape}, support vectors {self.support.shape}, coefficients "
                f"{self.coefficients.shape}"
            )
        if self.columns.min() < 0 or not np.all(self.scale > 0.0) or not self.gamma > 0.0:
            raise ContactInputError(
                "RBF SVM arrays out of range: columns must be >= 0, scale > 0 and gamma > 0"
            )
        self.support_sq = np.sum(self.support**2, axis=1)  # (K,)

    @property
    def n_columns_in(self) -> int:
        """Smallest number of input feature columns the scorer can read (max column + 1)."""
        return int(self.columns.max()) + 1

    def __call__(self, features: FloatArray) -> FloatArray:
        """(F, m) full feature rows -> (F,) decision values."""
        return self.from_selected(features[:, self.columns])

    def from_selected(self, selected: FloatArray) -> FloatArray:
        """(F, d) selected feature columns -> (F,) decision values."""
        z = (selected - self.mean) / self.scale  # (F, d)
        distance = self.support_sq[None, :] - 2.0 * z @ self.support.T + np.sum(z * z, 1)[:, None]
        values: FloatArray = np.exp(-self.gamma * distance) @ self.coefficients + self.intercept
        return values

    def window_scorer(self, operator: FloatArray) -> Callable[[FloatArray], FloatArray]:
        r"""A scorer of raw (F, L) windows, with the feature map and the scaler folded in.

        With :math:`z = A x - c` (:math:`A = W_I / \sigma`, :math:`c = m / \sigma`) the kernel
        needs :math:`z` and :math:`S z`, with the kernel's exponent
        :math:`-\gamma \|s_k - z\|^2 = 2 \gamma s_k^\top z - \gamma \|s_k\|^2 - \gamma \|z\|^2`
        (the factor 2 gamma folded into the matrices). When the selection d is smaller than the
        window L it computes z (L d products per window) then :math:`S z` (d K); otherwise one
        product of x with the stacked :math:`[A; 2 \gamma S A]` (L (d + K)) gives both.

        Args:
            operator: (m, L) full feature map, features = operator @ window.

        Returns:
            A function (F, L) windows -> (F,) decision values.
        """
        A = operator[self.columns] / self.scale[:, None]  # (d, L)
        c = self.mean / self.scale  # (d,)
        d, length = A.shape
        gamma, coefficients, intercept = self.gamma, self.coefficients, self.intercept
        # -gamma ||s_k - z||^2 = 2 gamma s_k^T z - gamma ||s_k||^2 - gamma ||z||^2
        bias = -gamma * self.support_sq  # (K,)
        if length <= d:
            stacked = np.ascontiguousarray(
                np.vstack([A, 2.0 * gamma * (self.support @ A)]).T
            )  # (L, d + K)
            bias = bias - 2.0 * gamma * (self.support @ c)  # S z = S A x - S c

            def score_stacked(windows: FloatArray) -> FloatArray:
                product = windows @ stacked  # (F, d + K)
                z = product[:, :d] - c
                exponent = product[:, d:] + bias
                exponent -= gamma * np.einsum("fd,fd->f", z, z)[:, None]
                values: FloatArray = np.exp(exponent, out=exponent) @ coefficients + intercept
                return values

            return score_stacked
        projection = np.ascontiguousarray(A.T)  # (L, d)
        scaled_support_t = np.ascontiguousarray(2.0 * gamma * self.support.T)  # (d, K)

        def score_two_step(windows: FloatArray) -> FloatArray:
            z = windows @ projection - c  # (F, d)
            exponent = z @ scaled_support_t + bias
            exponent -= gamma * np.einsum("fd,fd->f", z, z)[:, None]
            values: FloatArray = np.exp(exponent, out=exponent) @ coefficients + intercept
            return values

        return score_two_step


def calibrate_logistic(decision: npt.ArrayLike, labels: npt.ArrayLike) -> tuple[float, float]:
    """Fit p = 1 / (1 + exp(-(a f + b))) to held-out decision values f and labels (+1 contact)."""
    values = np.asarray(decision, dtype=np.float64).reshape(-1, 1)
    model = LogisticRegression(C=1e6).fit(values, np.asarray(labels) == 1)
    return float(model.coef_[0, 0]), float(model.intercept_[0])


def _logistic(value: float) -> float:
    """1 / (1 + e^-v) without overflow (math on floats: cheaper than NumPy for a few flippers)."""
    if value >= 0.0:
        return 1.0 / (1.0 + math.exp(-value))
    grown = math.exp(value)
    return grown / (1.0 + grown)


def _positive(name: str, value: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ContactInputError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


class ContactDetector:
    """Sliding-window contact detector for F flippers (module docstring).

    Args:
        model: A fitted binary classifier on wavelet-packet features (``classes_[1]`` = contact),
            e.g. :func:`carote.contact.pipelines.fgm_rbf_svm` fitted, or an :class:`RBFSVMScorer`
            (as :mod:`carote.contact.model_file` rebuilds one).
        exponent: N, window of L = 2^N (decimated) samples, 1 <= N <= 12.
        height: Tree height h used to train ``model``.
        n_flippers: F, residual channels per call.
        wavelet: Wavelet of the features.
        mode: pywt extension mode of the features.
        order: Leaf order of the features.
        decimation: q, recording-rate samples averaged into one window sample (:func:`block_mean`).
        stride: Window samples between classifier evaluations (1: each new window sample).
        calibration: (a, b) of the logistic map from decision to probability.
        threshold: Probability at or above which a window says contact (the raw decision).
        confirm: Consecutive evaluations with a raw contact before ``contact`` turns on.
        release: Consecutive evaluations without one before ``contact`` turns off (1 and 1:
            ``contact`` is the raw decision).
        n_extra_signals: E, extra signals per flipper per call (0: residual only).
        extra_features: With E > 0, the map of extra-signal windows (F, S, E) over the window's
            span S = L q at the recording rate to (F, k) features, appended after the
            wavelet-packet features (e.g. ``carote.contact.extra_features.window_extra_features``).
    """

    def __init__(
        self,
        model: Any,
        *,
        exponent: int,
        height: int,
        n_flippers: int = 1,
        wavelet: str = "db5",
        mode: str = "symmetric",
        order: LeafOrder = "natural",
        decimation: int = 1,
        stride: int = 1,
        calibration: tuple[float, float] = (1.0, 0.0),
        threshold: float = 0.5,
        confirm: int = 1,
        release: int = 1,
        n_extra_signals: int = 0,
        extra_features: ExtraFeatureMap | None = None,
    ) -> None:
        """Validate the settings once and allocate the buffers."""
        n_flippers = _positive("n_flippers", n_flippers)
        stride = _positive("stride", stride)
        decimation = _positive("decimation", decimation)
        self.confirm = _positive("confirm", confirm)
        self.release = _positive("release", release)
        if isinstance(exponent, bool) or int(exponent) != exponent or not 1 <= exponent <= 12:
            raise ContactInputError(
                f"exponent must be an integer in 1..12 (L = 2^N), got {exponent!r}"
            )
        if not 0.0 < threshold < 1.0:
            raise ContactInputError(f"threshold must be in (0, 1), got {threshold}")
        if int(n_extra_signals) < 0 or (int(n_extra_signals) > 0) != (extra_features is not None):
            raise ContactInputError(
                "n_extra_signals > 0 needs an extra_features map and 0 needs none, got "
                f"n_extra_signals={n_extra_signals} and extra_features={extra_features!r}"
            )
        self.length = 2 ** int(exponent)
        self.decimation = decimation
        self.span = self.length * decimation
        self.layout = wavelet_packet_layout(
            self.length, height, wavelet=wavelet, mode=mode, order=order
        )
        operator = wavelet_packet_features(
            np.eye(self.length), height, wavelet=wavelet, mode=mode, order=order
        ).T  # (n_features, L): features = operator @ window
        self._operator = np.ascontiguousarray(operator.T)  # (L, n_features)
        self.n_extra_signals = int(n_extra_signals)
        self._extra_features = extra_features
        n_extra_features = 0
        if extra_features is not None:
            probe = np.asarray(
                extra_features(np.zeros((1, self.span, self.n_extra_signals))), dtype=np.float64
            )
            n_extra_features = int(probe.shape[-1])
        self.n_features = self.layout.n_features + n_extra_features
        scorer = model if isinstance(model, RBFSVMScorer) else None
        if scorer is None:
            try:
                scorer = RBFSVMScorer(model)
            except ContactInputError:
                scorer = None
        expected = scorer.n_columns_in if scorer is not None else None
        declared = getattr(model, "n_features_in_", None)
        if (declared is not None and declared != self.n_features) or (
            expected is not None and expected > self.n_features
        ):
            raise ContactInputError(
                f"model expects {declared or expected} features; N={exponent}, h={height} gives "
                f"{self.layout.n_features} wavelet-packet features + {n_extra_features} extra"
            )
        self._scorer = scorer
        self._window_score: Callable[[FloatArray], FloatArray] | None = None
        if scorer is not None and extra_features is None:
            self._window_score = scorer.window_scorer(operator)
        self._model = model
        self.n_flippers = n_flippers
        self.stride = stride
        self.calibration = (float(calibration[0]), float(calibration[1]))
        self.threshold = float(threshold)
        self._shape = (n_flippers,)
        self._buffer = np.zeros((2 * self.length, n_flippers))  # rows: samples (cheap writes)
        self._accumulator = np.zeros(n_flippers)
        self._extra_shape = (n_flippers, self.n_extra_signals)
        self._extra_buffer = np.zeros((n_flippers, 2 * self.span, self.n_extra_signals))
        self.reset()

    def reset(self) -> None:
        """Forget the buffered samples."""
        self._buffer[:] = 0.0
        self._extra_buffer[:] = 0.0
        self._accumulator[:] = 0.0
        self._state = [False] * self.n_flippers  # debounced decision per flipper
        self._hits = [0] * self.n_flippers  # consecutive raw contacts
        self._misses = [0] * self.n_flippers  # consecutive raw misses
        self._calls = 0  # recording-rate samples seen
        self._count = 0  # window (decimated) samples seen
        self._phase = 0  # samples in the current block
        self._idle = DetectorOutput(
            probability=np.full(self.n_flippers, 0.5),
            contact=np.zeros(self.n_flippers, dtype=bool),
            decision=np.zeros(self.n_flippers),
            ready=False,
            evaluated=False,
        )
        self._last = self._idle

    def _check(self, name: str, value: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
        array = np.asarray(value, dtype=np.float64)
        if array.size == math.prod(shape):
            array = array.reshape(shape)
        if array.shape != shape or not np.isfinite(array).all():
            raise ContactInputError(
                f"{name} must be {math.prod(shape)} finite values {shape}, got "
                f"{np.asarray(value)!r}"
            )
        return array

    def update(self, residual: npt.ArrayLike, extra: npt.ArrayLike | None = None) -> DetectorOutput:
        """Push one residual sample per flipper [N m] and return the current answer.

        Args:
            residual: (F,) samples at the recording rate (a scalar when F = 1).
            extra: (F, E) extra-signal samples (order of the model's extra signals); required
                when the detector has E > 0 extra signals, ignored otherwise.

        Returns:
            Probability and decision per flipper.

        Raises:
            ContactInputError: A sample has the wrong shape or is not finite.
        """
        sample = residual
        if (
            type(sample) is not np.ndarray
            or sample.shape != self._shape
            or sample.dtype != np.float64
            or not math.isfinite(sum(sample.tolist()))  # NaN or inf propagate to the sum
        ):
            sample = self._check("residual", residual, self._shape)
        if self.n_extra_signals:
            if extra is None:
                raise ContactInputError(
                    f"this detector's model needs {self.n_extra_signals} extra signals per "
                    "flipper: pass extra=(F, E) samples"
                )
            slot = self._calls % self.span
            values = self._check("extra", extra, self._extra_shape)
            self._extra_buffer[:, slot, :] = values
            self._extra_buffer[:, slot + self.span, :] = values
        self._calls += 1
        if self.decimation > 1:
            self._accumulator += sample
            self._phase += 1
            if self._phase < self.decimation:
                return self._repeat()
            sample = self._accumulator / self.decimation
            self._accumulator[:] = 0.0
            self._phase = 0
        slot = self._count % self.length
        self._buffer[slot] = sample
        self._buffer[slot + self.length] = sample
        self._count += 1
        if self._count < self.length or (self._count - self.length) % self.stride:
            return self._repeat()
        start = self._count % self.length
        window = self._buffer[start : start + self.length].T  # (F, L) view, oldest sample first
        if self._window_score is not None:
            decision = self._window_score(window)
        else:
            features = window @ self._operator  # (F, n_features)
            if self._extra_features is not None:
                first = self._calls % self.span
                extra_window = self._extra_buffer[:, first : first + self.span, :]  # (F, S, E)
                features = np.hstack([features, self._extra_features(extra_window)])
            if self._scorer is not None:
                decision = self._scorer(features)
            else:
                decision = np.asarray(self._model.decision_function(features), dtype=np.float64)
        probabilities, contacts = self._decide(decision.tolist())
        self._last = DetectorOutput(
            probability=np.array(probabilities),
            contact=np.array(contacts),
            decision=decision,
            ready=True,
            evaluated=True,
        )
        return self._last

    def _decide(self, decision: list[float]) -> tuple[list[float], list[bool]]:
        """Probability, raw contact (p >= threshold) and debounced contact, flipper by flipper.

        The debounce is a hysteresis: on after ``confirm`` raw contacts in a row, off after
        ``release`` misses (plain Python on the few flippers: cheaper than NumPy calls).
        """
        a, b = self.calibration
        threshold, confirm, release = self.threshold, self.confirm, self.release
        state, hits, misses = self._state, self._hits, self._misses
        probabilities = [_logistic(a * value + b) for value in decision]
        for i, probability in enumerate(probabilities):
            if probability >= threshold:
                hits[i] += 1
                misses[i] = 0
                if hits[i] >= confirm:
                    state[i] = True
            else:
                misses[i] += 1
                hits[i] = 0
                if misses[i] >= release:
                    state[i] = False
        return probabilities, list(state)

    def _repeat(self) -> DetectorOutput:
        """The last answer, marked as not evaluated on this call."""
        last = self._last
        if last.evaluated:
            last = self._last = DetectorOutput(
                last.probability, last.contact, last.decision, True, False
            )
        return last
