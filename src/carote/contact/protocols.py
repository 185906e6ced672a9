"""The two evaluation protocols of the contact sweep: the thesis's and an honest one (issue 12).

* ``"thesis"`` (Algorithm 1): a random 70/30 split of the *windows*, k-fold cross-validation on
  the training part for (C, gamma), and the (B, C1) pair kept by its **test** accuracy (line 13:
  ``if a >= acc``). Overlapping windows of one episode fall on both sides of the split, and the
  test split chooses the model: both bias the test accuracy upwards.
* ``"honest"``: the courses are split first; the held-out courses (``test_courses``) are
  never trained on. The episodes of the other courses are split 70/30 *by episode* (every window
  of an episode on one side), the cross-validation folds are grouped by episode too, and every
  choice (B, C1, C, gamma) is made on the validation folds' balanced accuracy. The model is then
  tested once on the held-out episodes (``test``) and once on the held-out courses
  (``heldout``).

:func:`window_metrics` gives the numbers reported for every split.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from sklearn.metrics import (  # type: ignore[import-untyped]
    accuracy_score,
    balanced_accuracy_score,
    f1_score,
    roc_auc_score,
)
from sklearn.model_selection import StratifiedGroupKFold, StratifiedKFold  # type: ignore[import-untyped]

from carote.contact.errors import ContactInputError

__all__ = [
    "PROTOCOLS",
    "ProtocolSplit",
    "choose_test_courses",
    "honest_split",
    "subsample",
    "thesis_split",
    "window_metrics",
]

IntArray = npt.NDArray[np.int64]
Protocol = Literal["thesis", "honest"]
PROTOCOLS: tuple[Protocol, ...] = ("thesis", "honest")


@dataclass(frozen=True)
class ProtocolSplit:
    """Indices of one protocol's split of a window set.

    Attributes:
        protocol: ``"thesis"`` or ``"honest"``.
        train: Training windows (D1).
        test: Test windows (D2): random windows (thesis) or held-out episodes (honest).
        heldout: Windows of the held-out courses (honest; empty for the thesis protocol).
        folds: k (fit, validate) pairs of *positions in* ``train``.
        test_courses: The held-out course names (honest).
    """

    protocol: Protocol
    train: IntArray
    test: IntArray
    heldout: IntArray
    folds: tuple[tuple[IntArray, IntArray], ...]
    test_courses: tuple[str, ...] = ()


def subsample(index: IntArray, limit: int | None, seed: int) -> IntArray:
    """At most ``limit`` of ``index``, drawn uniformly without replacement (sorted); all if None."""
    if limit is None or index.size <= limit:
        return index
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(index, size=limit, replace=False)).astype(np.int64)


def _folds(
    labels: npt.NDArray[np.int64], groups: npt.NDArray[np.str_] | None, folds: int, seed: int
) -> tuple[tuple[IntArray, IntArray], ...]:
    if groups is None:
        count = min(folds, int(np.bincount((labels == 1).astype(int)).min()))
        splitter = StratifiedKFold(n_splits=max(count, 2), shuffle=True, random_state=seed)
        pairs = splitter.split(np.zeros(labels.size), labels)
    else:
        count = min(folds, np.unique(groups).size)
        if count < 2:
            raise ContactInputError(
                f"grouped cross-validation needs at least 2 training episodes, got {count}"
            )
        splitter = StratifiedGroupKFold(n_splits=count, shuffle=True, random_state=seed)
        pairs = splitter.split(np.zeros(labels.size), labels, groups)
    return tuple((a.astype(np.int64), b.astype(np.int64)) for a, b in pairs)


def thesis_split(
    labels: npt.ArrayLike,
    seed: int = 0,
    *,
    test_fraction: float = 0.3,
    folds: int = 5,
    max_train: int | None = None,
    max_test: int | None = None,
) -> ProtocolSplit:
    """Algorithm 1's split (line 6): random windows, ``test_fraction`` of them for the test.

    ``max_train`` / ``max_test`` draw at most that many windows from each side (the sweep's
    budget); the folds are stratified k-fold over the training windows.

    Raises:
        ContactInputError: Fewer than 2 windows of each class, or a bad fraction.
    """
    y = np.asarray(labels, dtype=np.int64)
    if not 0.0 < test_fraction < 1.0:
        raise ContactInputError(f"test_fraction must be in (0, 1), got {test_fraction}")
    if min(int((y == 1).sum()), int((y == -1).sum())) < 2:
        raise ContactInputError("the thesis split needs at least 2 windows of each class")
    rng = np.random.default_rng(seed)
    order = rng.permutation(y.size).astype(np.int64)
    cut = round(test_fraction * y.size)
    test = subsample(np.sort(order[:cut]), max_test, seed + 1)
    train = subsample(np.sort(order[cut:]), max_train, seed + 2)
    empty = np.zeros(0, dtype=np.int64)
    return ProtocolSplit("thesis", train, test, empty, _folds(y[train], None, folds, seed))


def choose_test_courses(
    courses: Sequence[str], fraction: float = 0.3, seed: int = 0
) -> tuple[str, ...]:
    """A seeded draw of round(fraction x courses) course names (at least 1, at most all but 1).

    Raises:
        ContactInputError: Fewer than 2 distinct courses.
    """
    names = sorted(set(courses))
    if len(names) < 2:
        raise ContactInputError(
            f"held-out courses need at least 2 courses in the data, got {names}"
        )
    count = min(max(1, round(fraction * len(names))), len(names) - 1)
    rng = np.random.default_rng(seed)
    return tuple(sorted(str(c) for c in rng.choice(names, size=count, replace=False)))


def honest_split(
    labels: npt.ArrayLike,
    groups: npt.ArrayLike,
    courses: npt.ArrayLike,
    test_courses: Sequence[str],
    seed: int = 0,
    *,
    test_fraction: float = 0.3,
    folds: int = 5,
    max_train: int | None = None,
    max_test: int | None = None,
) -> ProtocolSplit:
    """The honest split: held-out courses, then a 70/30 split by episode of the others.

    Per training course, ceil(test_fraction x its episodes) episodes (at least one when the
    course has two or more) go to the test side. Folds are stratified and grouped by episode.

    Raises:
        ContactInputError: A named test course is absent, no training course is left, or the
            training side has fewer than 2 episodes.
    """
    y = np.asarray(labels, dtype=np.int64)
    group = np.asarray(groups).astype(str)
    course = np.asarray(courses).astype(str)
    present = set(course.tolist())
    missing = sorted(set(test_courses) - present)
    if missing:
        raise ContactInputError(
            f"held-out course(s) {missing} are not in the data; courses: {sorted(present)}"
        )
    held = np.isin(course, list(test_courses))
    if held.all():
        raise ContactInputError("every course is held out: no course is left to train on")
    rng = np.random.default_rng(seed)
    test_groups: list[str] = []
    for name in sorted(present - set(test_courses)):
        episodes = np.unique(group[course == name])
        take = math.ceil(test_fraction * episodes.size) if episodes.size >= 2 else 0
        test_groups.extend(str(g) for g in rng.choice(episodes, size=take, replace=False))
    in_test = np.isin(group, test_groups) & ~held
    all_index = np.arange(y.size, dtype=np.int64)
    train = subsample(all_index[~held & ~in_test], max_train, seed + 2)
    test = subsample(all_index[in_test], max_test, seed + 1)
    heldout = subsample(all_index[held], max_test, seed + 3)
    return ProtocolSplit(
        "honest",
        train,
        test,
        heldout,
        _folds(y[train], group[train], folds, seed),
        tuple(sorted(test_courses)),
    )


def window_metrics(
    labels: npt.ArrayLike, predicted: npt.ArrayLike, score: npt.ArrayLike | None = None
) -> dict[str, float]:
    """Accuracy, balanced accuracy, F1 (contact = positive), ROC-AUC, prior and majority rate.

    ``roc_auc`` is NaN when ``score`` is None or one class is absent; ``f1`` is 0 when no
    window is predicted or labelled contact. Empty inputs give NaN everywhere and ``count`` 0.
    """
    y = np.asarray(labels, dtype=np.int64)
    p = np.asarray(predicted, dtype=np.int64)
    nan = float("nan")
    if y.size == 0:
        keys = ("accuracy", "balanced_accuracy", "f1", "roc_auc", "prior", "majority")
        return {**dict.fromkeys(keys, nan), "count": 0.0}
    prior = float(np.mean(y == 1))
    both = 0.0 < prior < 1.0
    auc = nan
    if score is not None and both:
        auc = float(roc_auc_score(y, np.asarray(score, dtype=np.float64)))
    return {
        "accuracy": float(accuracy_score(y, p)),
        "balanced_accuracy": float(balanced_accuracy_score(y, p)) if both else nan,
        "f1": float(f1_score(y, p, pos_label=1, zero_division=0.0)),
        "roc_auc": auc,
        "prior": prior,
        "majority": max(prior, 1.0 - prior),
        "count": float(y.size),
    }
