"""Score a contact model by running its online detector sample by sample over recorded episodes.

For each episode the detector (:meth:`ContactModel.detector`, one channel per flipper) receives the
residual one sample at a time, as on the robot, so the figures include everything the online path
does (the block-mean decimation, the ring buffer, the folded feature map). Two kinds of scores:

* **Window scores** at every call where the detector evaluated: the window ending at that sample is
  labelled contact when the mean of its per-sample tags over the span L q reaches the model's
  ``label_threshold`` (the training rule), and compared with the decision (accuracy, balanced
  accuracy, F1) and the probability (ROC-AUC).
* **Event scores** (:mod:`carote.contact.event_metrics`) of the decision held between evaluations,
  per flipper, from the first sample where the detector is ready.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.metrics import (  # type: ignore[import-untyped]
    accuracy_score,
    balanced_accuracy_score,
    f1_score,
    roc_auc_score,
)

from carote.contact.errors import ContactInputError
from carote.contact.event_metrics import EventMetrics, event_metrics
from carote.contact.model_file import EXTRA_FEATURES_MODULE, ContactModel
from carote.datasets.episodes import DatasetEpisode
from carote.vehicles.episode import EpisodeRecord

__all__ = [
    "DetectorEvaluation",
    "EpisodeDetections",
    "WindowScores",
    "check_episodes",
    "check_record",
    "detect_episode",
    "evaluate_model",
    "window_scores",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class WindowScores:
    """Window-level scores of decisions against window labels.

    Attributes:
        accuracy: Fraction of windows classified right.
        balanced_accuracy: Mean of the two per-class recalls.
        f1: F1 score of the contact class.
        roc_auc: Area under the ROC curve of the probability (NaN with one class only).
        prior: Fraction of contact windows (the majority rate is max(prior, 1 - prior)).
        windows: Number of windows scored.
    """

    accuracy: float
    balanced_accuracy: float
    f1: float
    roc_auc: float
    prior: float
    windows: int


@dataclass(frozen=True)
class EpisodeDetections:
    """What the online detector said over one episode.

    Attributes:
        contact: (n, F) decision at every sample (held between evaluations; False until ready).
        probability: (n, F) probability at every sample (0.5 until ready).
        evaluated: (n,) whether the classifier ran at that sample.
        labels: (n, F) window label (mean tag over the span ending there >= the label threshold).
        ready: First sample at which a full window had been seen.
    """

    contact: BoolArray
    probability: FloatArray
    evaluated: BoolArray
    labels: BoolArray
    ready: int


@dataclass(frozen=True)
class DetectorEvaluation:
    """Window and event scores of a model over a set of episodes.

    Attributes:
        windows: Window scores over all episodes and flippers.
        events: Event scores over all episodes and flippers.
        by_course: Window scores per course.
        episodes: Episodes scored.
        rate_hz: Recording rate [Hz].
    """

    windows: WindowScores
    events: EventMetrics
    by_course: Mapping[str, WindowScores]
    episodes: int
    rate_hz: float

    def summary(self) -> dict[str, Any]:
        """Flat JSON-ready figures (NaN becomes None)."""

        def clean(value: float) -> float | None:
            return None if not np.isfinite(value) else round(float(value), 6)

        w, e = self.windows, self.events
        return {
            "accuracy": clean(w.accuracy),
            "balanced_accuracy": clean(w.balanced_accuracy),
            "f1": clean(w.f1),
            "roc_auc": clean(w.roc_auc),
            "prior": clean(w.prior),
            "windows": w.windows,
            "latency_median_s": clean(e.latency_median_s),
            "latency_p95_s": clean(e.latency_p95_s),
            "contacts": e.events,
            "missed_contacts": e.missed,
            "false_alarms": e.false_alarms,
            "false_alarms_per_min": clean(e.false_alarms_per_min),
            "scored_flipper_minutes": clean(e.duration_s / 60.0),
            "episodes": self.episodes,
            "event_rules": {
                "merge_gap_s": e.merge_gap_s,
                "min_contact_s": e.min_contact_s,
                "tolerance_s": e.tolerance_s,
            },
            "balanced_accuracy_by_course": {
                course: clean(scores.balanced_accuracy) for course, scores in self.by_course.items()
            },
        }


def window_scores(labels: BoolArray, decisions: BoolArray, probability: FloatArray) -> WindowScores:
    """Window scores of (M,) labels, decisions and probabilities."""
    truth = np.asarray(labels, dtype=bool)
    if truth.size == 0:
        nan = float("nan")
        return WindowScores(nan, nan, nan, nan, nan, 0)
    both = truth.any() and not truth.all()
    return WindowScores(
        accuracy=float(accuracy_score(truth, decisions)),
        balanced_accuracy=float(balanced_accuracy_score(truth, decisions)) if both else np.nan,
        f1=float(f1_score(truth, decisions, zero_division=0.0)),
        roc_auc=float(roc_auc_score(truth, probability)) if both else float("nan"),
        prior=float(truth.mean()),
        windows=int(truth.size),
    )


def _extra_signals(model: ContactModel, record: EpisodeRecord) -> FloatArray | None:
    """(n, F, E) extra signals of a record for a model that uses them."""
    if not model.features.extra_signals:
        return None
    module = importlib.import_module(EXTRA_FEATURES_MODULE)
    flippers = record.residual_nm.shape[1]
    signals: FloatArray = np.stack(
        [module.flipper_extra_signals(record, f) for f in range(flippers)], axis=1
    )
    return signals


def check_record(record: EpisodeRecord, name: str, *, rate_hz: float | None, span: int) -> None:
    """Refuse a record a model cannot use: NaN residuals, another rate, shorter than a window.

    Args:
        record: The episode.
        name: How to name it in errors (its file).
        rate_hz: The model's recording rate [Hz] (None: any positive rate).
        span: Samples a window covers.

    Raises:
        ContactInputError: Naming the episode and what is wrong.
    """
    residual = record.residual_nm
    if residual.ndim != 2 or not np.isfinite(residual).all():
        raise ContactInputError(
            f"{name}: residual_nm must be finite (n, F) samples (was an observer run?), got "
            f"shape {residual.shape} with {int(np.sum(~np.isfinite(residual)))} non-finite"
        )
    if not record.dt_s > 0.0:
        raise ContactInputError(f"{name}: dt_s must be > 0, got {record.dt_s}")
    rate = 1.0 / record.dt_s
    if rate_hz is not None and not np.isclose(rate, rate_hz, rtol=1e-6):
        raise ContactInputError(
            f"{name}: recorded at {rate:g} Hz; the model was trained at {rate_hz:g} Hz"
        )
    if record.samples < span:
        raise ContactInputError(
            f"{name}: {record.samples} samples, fewer than one window span ({span} samples)"
        )
    if record.contact.shape != residual.shape:
        raise ContactInputError(
            f"{name}: contact labels {record.contact.shape} and residual {residual.shape} differ"
        )


def check_episodes(
    episodes: Sequence[DatasetEpisode], *, rate_hz: float | None, span: int
) -> float:
    """Load and :func:`check_record` every episode before any work; all must share one rate.

    Returns:
        The episodes' recording rate [Hz].

    Raises:
        ContactInputError: Naming the first episode that cannot be used.
    """
    for episode in episodes:
        record = episode.load()
        check_record(record, str(episode.path), rate_hz=rate_hz, span=span)
        rate_hz = 1.0 / record.dt_s if rate_hz is None else rate_hz
    if rate_hz is None:
        raise ContactInputError("no finished episodes to check")
    return rate_hz


def detect_episode(model: ContactModel, record: EpisodeRecord) -> EpisodeDetections:
    """Run a fresh online detector over a record, one sample per call.

    Args:
        model: The contact model.
        record: The episode (residual, contact tags, and the extra signals if the model uses them).

    Returns:
        Per-sample decisions, probabilities, evaluation marks and window labels.
    """
    residual = np.ascontiguousarray(record.residual_nm, dtype=np.float64)  # (n, F)
    n, flippers = residual.shape
    extras = _extra_signals(model, record)
    detector = model.detector(flippers)
    contact = np.zeros((n, flippers), dtype=bool)
    probability = np.full((n, flippers), 0.5)
    evaluated = np.zeros(n, dtype=bool)
    update = detector.update
    for k in range(n):
        output = update(residual[k], None if extras is None else extras[k])
        if output.ready:
            contact[k] = output.contact
            probability[k] = output.probability
            evaluated[k] = output.evaluated
    span = model.features.span
    tags = np.asarray(record.contact, dtype=np.float64)
    cumulative = np.vstack([np.zeros((1, flippers)), np.cumsum(tags, axis=0)])  # (n + 1, F)
    ends = np.arange(1, n + 1)
    starts = np.maximum(ends - span, 0)
    mean_tag = (cumulative[ends] - cumulative[starts]) / span
    labels = mean_tag >= model.features.label_threshold
    return EpisodeDetections(contact, probability, evaluated, labels, ready=span - 1)


def evaluate_model(
    model: ContactModel,
    episodes: Sequence[DatasetEpisode],
    *,
    progress: bool = False,
) -> DetectorEvaluation:
    """Window and event scores of ``model`` over ``episodes`` (module docstring).

    Args:
        model: The contact model.
        episodes: Finished dataset episodes (:func:`carote.datasets.dataset_episodes`).
        progress: Show a progress bar.

    Returns:
        The pooled scores and the per-course window scores.

    Raises:
        ContactInputError: No episodes, or an episode the model cannot score.
    """
    if not episodes:
        raise ContactInputError("no finished episodes to evaluate on")
    from rich.progress import Progress

    check_episodes(episodes, rate_hz=model.rate_hz, span=model.features.span)
    labels: dict[str, list[BoolArray]] = {}
    decisions: dict[str, list[BoolArray]] = {}
    probabilities: dict[str, list[FloatArray]] = {}
    channels: list[tuple[BoolArray, BoolArray]] = []
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("evaluating (online, sample by sample)", total=len(episodes))
        for episode in episodes:
            record = episode.load()
            check_record(record, str(episode.path), rate_hz=model.rate_hz, span=model.features.span)
            found = detect_episode(model, record)
            rows = found.evaluated
            labels.setdefault(episode.course, []).append(found.labels[rows].reshape(-1))
            decisions.setdefault(episode.course, []).append(found.contact[rows].reshape(-1))
            probabilities.setdefault(episode.course, []).append(found.probability[rows].reshape(-1))
            truth = np.asarray(record.contact, dtype=bool)
            for flipper in range(truth.shape[1]):
                channels.append(
                    (truth[found.ready :, flipper], found.contact[found.ready :, flipper])
                )
            bar.advance(task)
    by_course = {
        course: window_scores(
            np.concatenate(labels[course]),
            np.concatenate(decisions[course]),
            np.concatenate(probabilities[course]),
        )
        for course in sorted(labels)
    }
    pooled = window_scores(
        np.concatenate([np.concatenate(v) for v in labels.values()]),
        np.concatenate([np.concatenate(v) for v in decisions.values()]),
        np.concatenate([np.concatenate(v) for v in probabilities.values()]),
    )
    return DetectorEvaluation(
        windows=pooled,
        events=event_metrics(channels, model.rate_hz),
        by_course=by_course,
        episodes=len(episodes),
        rate_hz=model.rate_hz,
    )
