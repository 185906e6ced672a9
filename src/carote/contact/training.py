r"""Train the shipped contact model: WPD features, FGM selection, RBF SVM (thesis Algorithm 1).

:func:`train_contact_model` is what ``carote contact train`` runs, deterministically for a seed:

1. **Split by episode.** Within each course the episodes are shuffled with the seed and
   ``test_fraction`` of them (rounded, at least one where a course has two or more) are held
   out; windows of one episode never sit on both sides (overlapping windows leak otherwise).
2. **Windows.** Each flipper's residual is block-averaged by q (:func:`block_mean`, the causal
   decimation the online detector repeats) and cut into windows of L = 2^N samples every
   ``train_hop`` samples, labelled contact when their mean tag reaches ``label_threshold``
   (:func:`carote.contact.window_residual`). At most ``max_windows`` of them, drawn with the
   seed, are kept: the SVM's cost, and the online detector's (one kernel per support vector),
   grow with them.
3. **Features.** All leaf coefficients of a height-h db5 wavelet-packet tree (eq. 4.7,
   ``mode="symmetric"``).
4. **FGM** (eq. 4.9, :class:`carote.contact.FGMSelector`) with B = one leaf's coefficient count
   (the thesis's grid of multiples of it starts there) and C1 = ``fgm_c``.
5. **RBF SVM** on the standardized selection with C = ``svm_c``, gamma = 1 / d (scikit-learn's
   ``"scale"`` on unit-variance columns, d the number of selected features) and balanced class
   weights (contact is the minority class).
6. **Calibration.** The logistic probability map is fitted to out-of-fold decisions of the SVM
   (grouped k-fold over the training episodes, FGM's selection kept); the contact threshold is the
   probability at decision 0, so the raw decision is the SVM's.
7. **Debounce.** The detector's decision turns on after ``confirm`` consecutive raw contacts and
   off after ``release`` consecutive misses (evaluations, q samples apart): single-evaluation
   flicker was most of the false alarms (5 and 5, i.e. 10 ms at q = 2, were set looking at the
   held-out development episodes; the default dataset is the independent check).

The defaults (N = 6, h = 3, q = 2: a 128 ms window at 1 kHz) keep the median detection latency
under 100 ms; the sweep of issue 12 section 3 explores the grid.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.model_selection import GroupKFold  # type: ignore[import-untyped]
from sklearn.pipeline import Pipeline  # type: ignore[import-untyped]
from sklearn.preprocessing import StandardScaler  # type: ignore[import-untyped]
from sklearn.svm import SVC  # type: ignore[import-untyped]

from carote.contact.errors import ContactInputError
from carote.contact.evaluation import DetectorEvaluation, check_episodes, evaluate_model
from carote.contact.fgm_selector import FGMSelector
from carote.contact.model_file import EXTRA_FEATURES_MODULE, ContactModel, FeatureSettings
from carote.contact.online import RBFSVMScorer, block_mean, calibrate_logistic
from carote.contact.wavelet_packets import wavelet_packet_features, wavelet_packet_layout
from carote.contact.windows import window_residual
from carote.datasets.episodes import DatasetEpisode
from carote.vehicles.episode import EpisodeRecord

__all__ = [
    "TrainingResult",
    "TrainingSettings",
    "episode_extra_features",
    "episode_windows",
    "split_episodes",
    "train_contact_model",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class TrainingSettings:
    """Settings of :func:`train_contact_model` (module docstring for their roles).

    Attributes:
        exponent: N, window of L = 2^N decimated samples.
        height: Wavelet-packet tree height h.
        decimation: q, recording-rate samples averaged into one window sample.
        label_threshold: Mean tag at or above which a window is contact.
        train_hop: Decimated samples between training windows.
        max_windows: Cap on training windows (a seeded draw).
        fgm_c: FGM's loss weight C1.
        fgm_max_iterations: Cap on FGM's cutting-plane iterations.
        fgm_subproblem_tol: Relative duality-gap tolerance of FGM's MKL subproblems.
        svm_c: The RBF SVM's C.
        test_fraction: Fraction of each course's episodes held out.
        calibration_folds: Grouped folds of the out-of-fold calibration.
        confirm: Consecutive raw contacts (evaluations) before the decision turns on.
        release: Consecutive raw misses before it turns off.
        extra: Append the terrain signals' window features (flipper angle and rate, base roll
            and pitch rates, track speed; :mod:`carote.contact.extra_features`) to the
            wavelet-packet features.
    """

    exponent: int = 6
    height: int = 3
    decimation: int = 2
    label_threshold: float = 0.5
    train_hop: int = 16
    max_windows: int = 2000
    fgm_c: float = 0.5
    fgm_max_iterations: int = 10
    fgm_subproblem_tol: float = 1e-3
    svm_c: float = 4.0
    test_fraction: float = 0.3
    calibration_folds: int = 3
    confirm: int = 5
    release: int = 5
    extra: bool = False

    def __post_init__(self) -> None:
        """Check the ranges (:class:`ContactInputError` naming the setting)."""
        for name, low, high in (
            ("exponent", 3, 12),
            ("height", 1, 9),
            ("decimation", 1, 64),
            ("train_hop", 1, 4096),
            ("max_windows", 50, 10**6),
            ("fgm_max_iterations", 1, 100),
            ("calibration_folds", 2, 20),
            ("confirm", 1, 1000),
            ("release", 1, 1000),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or not low <= value <= high:
                raise ContactInputError(
                    f"{name} must be an integer in {low}..{high}, got {value!r}"
                )
        for name, lowest, highest in (
            ("label_threshold", 0.0, 1.0),
            ("test_fraction", 0.0, 0.9),
        ):
            number = float(getattr(self, name))
            if not lowest <= number <= highest:
                raise ContactInputError(f"{name} must be in [{lowest}, {highest}], got {number}")
        for name in ("fgm_c", "svm_c", "fgm_subproblem_tol"):
            if not float(getattr(self, name)) > 0.0:
                raise ContactInputError(f"{name} must be > 0, got {getattr(self, name)}")

    def features(self) -> FeatureSettings:
        """The feature settings a model trained with these stores."""
        return FeatureSettings(
            exponent=self.exponent,
            height=self.height,
            decimation=self.decimation,
            label_threshold=self.label_threshold,
            extra_signals=tuple(_extra_module().EXTRA_SIGNALS) if self.extra else (),
        )


def _extra_module() -> Any:
    """:mod:`carote.contact.extra_features`, or a :class:`ContactInputError` saying it is absent."""
    try:
        return importlib.import_module(EXTRA_FEATURES_MODULE)
    except ImportError as exc:
        raise ContactInputError(
            f"extra features need {EXTRA_FEATURES_MODULE}, which this installation lacks"
        ) from exc


@dataclass(frozen=True)
class TrainingResult:
    """A trained model and its held-out figures.

    Attributes:
        model: The trained model (its ``training`` notes repeat the figures below).
        held_out: Scores of the online detector on the held-out episodes (None if none).
        train_episodes: ``course/seed`` of the training episodes.
        test_episodes: ``course/seed`` of the held-out episodes.
        windows: Training windows used.
        prior: Fraction of contact among them.
        selected_features: Features FGM selected.
        active_subsets: FGM's active subsets.
        support_vectors: Support vectors of the SVM.
        fit_s: Wall time of windows, FGM, SVM and calibration [s].
        evaluate_s: Wall time of the held-out evaluation [s].
    """

    model: ContactModel
    held_out: DetectorEvaluation | None
    train_episodes: tuple[str, ...]
    test_episodes: tuple[str, ...]
    windows: int
    prior: float
    selected_features: int
    active_subsets: int
    support_vectors: int
    fit_s: float
    evaluate_s: float


def episode_key(episode: DatasetEpisode) -> str:
    """``course/seed``: names an episode across dataset folders (episodes are seeded)."""
    return f"{episode.course}/{episode.seed}"


def split_episodes(
    episodes: Sequence[DatasetEpisode], test_fraction: float, seed: int
) -> tuple[list[DatasetEpisode], list[DatasetEpisode]]:
    """Hold out ``test_fraction`` of each course's episodes (seeded; module docstring).

    Returns:
        (training, held-out) episodes, each in the input's order.
    """
    rng = np.random.default_rng(seed)
    held: set[int] = set()
    courses = sorted({e.course for e in episodes})
    for course in courses:
        members = [i for i, e in enumerate(episodes) if e.course == course]
        count = round(test_fraction * len(members))
        if test_fraction > 0.0 and len(members) >= 2:
            count = min(max(count, 1), len(members) - 1)
        held.update(members[j] for j in rng.permutation(len(members))[:count])
    train = [e for i, e in enumerate(episodes) if i not in held]
    test = [e for i, e in enumerate(episodes) if i in held]
    return train, test


def episode_windows(
    record: EpisodeRecord, settings: TrainingSettings
) -> tuple[FloatArray, IntArray]:
    """Labelled training windows of every flipper of a record.

    Returns:
        (M, L) windows of the block-averaged residual and their (M,) labels (+1 contact).
    """
    windows, labels = [], []
    q = settings.decimation
    for flipper in range(record.residual_nm.shape[1]):
        residual = block_mean(record.residual_nm[:, flipper], q)
        tags = block_mean(record.contact[:, flipper].astype(np.float64), q)
        cut = window_residual(
            residual,
            tags,
            settings.exponent,
            hop=settings.train_hop,
            threshold=settings.label_threshold,
        )
        windows.append(cut.windows)
        labels.append(cut.labels)
    return np.vstack(windows), np.concatenate(labels)


def episode_extra_features(record: EpisodeRecord, settings: TrainingSettings) -> FloatArray:
    """Window features of the extra signals, row for row beside :func:`episode_windows`.

    Each training window covers recording-rate samples [start, start + L q); the extra signals
    of its flipper (``flipper_extra_signals``) over that span go through
    ``window_extra_features``, as the online detector does with its buffer.

    Returns:
        (M, k) features.
    """
    module = _extra_module()
    q, length = settings.decimation, 2**settings.exponent
    span = length * q
    rows = []
    for flipper in range(record.residual_nm.shape[1]):
        blocks = record.residual_nm.shape[0] // q
        starts = np.arange((blocks - length) // settings.train_hop + 1) * settings.train_hop * q
        signals = np.asarray(module.flipper_extra_signals(record, flipper), dtype=np.float64)
        windows = np.lib.stride_tricks.sliding_window_view(signals, span, axis=0)[starts]
        rows.append(module.window_extra_features(np.swapaxes(windows, 1, 2)))  # (M, S, E)
    return np.vstack(rows).astype(np.float64)


def _calibration(
    features: FloatArray, labels: IntArray, groups: IntArray, svm: SVC, folds: int
) -> tuple[float, float]:
    """Logistic (a, b) on out-of-fold SVM decisions, folds grouped by episode."""
    n_groups = np.unique(groups).size
    if n_groups < 2:
        return 1.0, 0.0
    decision = np.zeros(labels.size)
    for train, test in GroupKFold(n_splits=min(folds, n_groups)).split(features, labels, groups):
        if np.unique(labels[train]).size < 2:
            return 1.0, 0.0
        model = SVC(**svm.get_params()).fit(features[train], labels[train])
        decision[test] = model.decision_function(features[test])
    return calibrate_logistic(decision, labels)


def train_contact_model(
    episodes: Sequence[DatasetEpisode],
    settings: TrainingSettings | None = None,
    *,
    seed: int = 0,
    evaluate: bool = True,
    progress: bool = False,
) -> TrainingResult:
    """Train a contact model on dataset episodes (module docstring).

    Args:
        episodes: Finished episodes (:func:`carote.datasets.dataset_episodes`).
        settings: Training settings (default :class:`TrainingSettings`).
        seed: Seed of the split and of the window draw.
        evaluate: Score the online detector on the held-out episodes.
        progress: Show progress bars.

    Returns:
        The model and its held-out figures.

    Raises:
        ContactInputError: A negative seed, too few episodes, an episode without residual, or
            one class only.
    """
    settings = TrainingSettings() if settings is None else settings
    if not (isinstance(seed, int) and seed >= 0):
        raise ContactInputError(f"seed (--seed) must be an integer >= 0, got {seed!r}")
    if len(episodes) < 2:
        raise ContactInputError(
            f"training needs at least 2 finished episodes (one to hold out), got {len(episodes)}"
        )
    started = time.perf_counter()
    train, test = split_episodes(episodes, settings.test_fraction, seed)
    span = settings.features().span
    rate_hz = check_episodes(episodes, rate_hz=None, span=span)  # every one, before any work
    feature_settings = settings.features()  # fails early if extra features are asked and absent
    windows, labels, groups, extras = [], [], [], []
    for index, episode in enumerate(train):
        record = episode.load()
        cut, tags = episode_windows(record, settings)
        if settings.extra:
            extras.append(episode_extra_features(record, settings))
        windows.append(cut)
        labels.append(tags)
        groups.append(np.full(tags.size, index, dtype=np.int64))
    all_windows, all_labels = np.vstack(windows), np.concatenate(labels)
    all_groups = np.concatenate(groups)
    all_extras = np.vstack(extras) if extras else np.zeros((all_labels.size, 0))
    rng = np.random.default_rng(seed)
    if all_labels.size > settings.max_windows:
        keep = np.sort(rng.choice(all_labels.size, settings.max_windows, replace=False))
        all_windows, all_labels, all_groups = all_windows[keep], all_labels[keep], all_groups[keep]
        all_extras = all_extras[keep]
    if np.unique(all_labels).size < 2:
        raise ContactInputError(
            "the training windows hold one class only (no contact or only contact): record "
            "episodes with both"
        )
    layout = wavelet_packet_layout(2**settings.exponent, settings.height)
    features = np.hstack([wavelet_packet_features(all_windows, settings.height), all_extras])
    selector = FGMSelector(
        subset_size=layout.coefficients_per_leaf,
        C=settings.fgm_c,
        max_iterations=settings.fgm_max_iterations,
        subproblem_tol=settings.fgm_subproblem_tol,
    ).fit(features, all_labels)
    selected = selector.transform(features)
    scaler = StandardScaler().fit(selected)
    scaled = scaler.transform(selected)
    svm = SVC(
        C=settings.svm_c,
        kernel="rbf",
        gamma=1.0 / scaled.shape[1],
        class_weight="balanced",
        random_state=seed,
    ).fit(scaled, all_labels)
    pipeline = Pipeline([("select", selector), ("scale", scaler), ("svm", svm)])
    a, b = _calibration(scaled, all_labels, all_groups, svm, settings.calibration_folds)
    if not a > 0.0:
        a, b = 1.0, 0.0  # a decision that does not rise with contact: keep the SVM's own scale
    threshold = float(np.clip(1.0 / (1.0 + np.exp(-b)), 1e-6, 1.0 - 1e-6))
    fit_s = time.perf_counter() - started
    notes: dict[str, Any] = {
        "command": "carote contact train",
        "seed": seed,
        "settings": asdict(settings),
        "courses": sorted({e.course for e in episodes}),
        "train_episodes": [episode_key(e) for e in train],
        "test_episodes": [episode_key(e) for e in test],
        "windows": int(all_labels.size),
        "prior": float(np.mean(all_labels == 1)),
        "selected_features": int(selector.get_support().sum()),
        "active_subsets": int(selector.n_active_subsets_),
        "support_vectors": int(svm.support_vectors_.shape[0]),
    }
    model = ContactModel(
        features=feature_settings,
        scorer=RBFSVMScorer(pipeline),
        calibration=(a, b),
        threshold=threshold,
        rate_hz=rate_hz,
        training=notes,
        confirm=settings.confirm,
        release=settings.release,
    )
    held_out = None
    evaluate_started = time.perf_counter()
    if evaluate and test:
        held_out = evaluate_model(model, test, progress=progress)
        notes["held_out"] = held_out.summary()
        model = dataclasses.replace(model, training=notes)
    return TrainingResult(
        model=model,
        held_out=held_out,
        train_episodes=tuple(notes["train_episodes"]),
        test_episodes=tuple(notes["test_episodes"]),
        windows=int(all_labels.size),
        prior=float(notes["prior"]),
        selected_features=int(notes["selected_features"]),
        active_subsets=int(notes["active_subsets"]),
        support_vectors=int(notes["support_vectors"]),
        fit_s=fit_s,
        evaluate_s=time.perf_counter() - evaluate_started,
    )
