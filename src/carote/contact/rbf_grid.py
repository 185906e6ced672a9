r"""Algorithm 1's ``crossValid`` (line 11): an RBF SVM's (C, gamma) chosen by k-fold validation.

The columns are standardized on the training windows, then for every gamma the kernel
:math:`K_{ij} = \exp(-\gamma \|x_i - x_j\|^2)` is computed once over the training windows and
each (C, fold) fit reads its sub-matrix (``SVC(kernel="precomputed")``): the same fits as
``GridSearchCV(SVC(kernel="rbf"))`` without recomputing the kernel per C and per fold. Both the
mean validation accuracy and balanced accuracy are kept; ``scoring`` picks which one chooses.
The chosen (C, gamma) is refitted on all training windows and scored on every test set.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from sklearn.metrics import balanced_accuracy_score  # type: ignore[import-untyped]
from sklearn.svm import SVC  # type: ignore[import-untyped]

from carote.contact.protocols import window_metrics

__all__ = ["RBFGridResult", "rbf_grid_search", "squared_distances"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Scoring = Literal["accuracy", "balanced_accuracy"]


@dataclass(frozen=True)
class RBFGridResult:
    """The chosen RBF SVM and its scores.

    Attributes:
        C: Chosen penalty C (the thesis's alpha_2 = log2 C).
        gamma: Chosen kernel width gamma [1 / standardized feature^2] (alpha_3 = log2 gamma).
        cv_accuracy: Mean validation accuracy of the chosen pair.
        cv_balanced_accuracy: Mean validation balanced accuracy of the chosen pair.
        tests: Metrics (:func:`carote.contact.protocols.window_metrics`) per named test set.
        fit_s: Wall time of the grid and the refit [s].
        support_vectors: Support vectors of the refitted model.
    """

    C: float
    gamma: float
    cv_accuracy: float
    cv_balanced_accuracy: float
    tests: Mapping[str, Mapping[str, float]]
    fit_s: float
    support_vectors: int


def squared_distances(a: FloatArray, b: FloatArray) -> FloatArray:
    """(n, m) squared Euclidean distances between the rows of a (n, d) and b (m, d)."""
    out = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * (a @ b.T)
    distances: FloatArray = np.maximum(out, 0.0)
    return distances


def rbf_grid_search(
    X_train: FloatArray,
    y_train: IntArray,
    folds: Sequence[tuple[IntArray, IntArray]],
    C_values: Sequence[float],
    gamma_values: Sequence[float],
    tests: Mapping[str, tuple[FloatArray, IntArray]],
    *,
    scoring: Scoring = "accuracy",
) -> RBFGridResult:
    """Choose (C, gamma) by k-fold validation, refit on all of ``X_train``, score ``tests``.

    Folds whose fitting part holds a single class are skipped (they cannot train an SVM);
    ties go to the first pair in (gamma, C) grid order.

    Args:
        X_train: (n, d) training features (standardized here with the training statistics).
        y_train: (n,) labels in {-1, +1}.
        folds: (fit, validate) position pairs into the training rows.
        C_values: Penalties to try.
        gamma_values: Kernel widths to try (on standardized columns).
        tests: ``{name: (X, y)}`` sets to score the refitted model on.
        scoring: Validation score that chooses: ``"accuracy"`` (the thesis) or
            ``"balanced_accuracy"`` (the honest protocol).

    Returns:
        The choice, its validation scores and the test metrics.
    """
    start = time.perf_counter()
    mean = X_train.mean(axis=0)
    scale = X_train.std(axis=0)
    scale = np.where(scale > 0.0, scale, 1.0)
    train = (X_train - mean) / scale
    distances = squared_distances(train, train)
    usable = [(a, b) for a, b in folds if np.unique(y_train[a]).size == 2 and b.size]
    accuracy = np.zeros((len(gamma_values), len(C_values)))
    balanced = np.zeros_like(accuracy)
    for g, gamma in enumerate(gamma_values):
        kernel = np.exp(-gamma * distances)
        for fit_rows, val_rows in usable:
            fit_kernel = kernel[np.ix_(fit_rows, fit_rows)]
            val_kernel = kernel[np.ix_(val_rows, fit_rows)]
            truth = y_train[val_rows]
            two = np.unique(truth).size == 2
            for c, penalty in enumerate(C_values):
                model = SVC(C=penalty, kernel="precomputed").fit(fit_kernel, y_train[fit_rows])
                guess = model.predict(val_kernel)
                accuracy[g, c] += float(np.mean(guess == truth))
                balanced[g, c] += (
                    float(balanced_accuracy_score(truth, guess))
                    if two
                    else float(np.mean(guess == truth))
                )
    count = max(len(usable), 1)
    accuracy /= count
    balanced /= count
    chooser = accuracy if scoring == "accuracy" else balanced
    flat = int(np.argmax(chooser))
    g, c = flat // chooser.shape[1], flat % chooser.shape[1]
    gamma, penalty = float(gamma_values[g]), float(C_values[c])
    model = SVC(C=penalty, gamma=gamma, kernel="rbf").fit(train, y_train)
    scored: dict[str, dict[str, float]] = {}
    for name, (features, labels) in tests.items():
        if labels.size == 0:
            scored[name] = window_metrics(labels, labels)
            continue
        standardized = (features - mean) / scale
        scored[name] = window_metrics(
            labels, model.predict(standardized), model.decision_function(standardized)
        )
    return RBFGridResult(
        C=penalty,
        gamma=gamma,
        cv_accuracy=float(accuracy[g, c]),
        cv_balanced_accuracy=float(balanced[g, c]),
        tests=scored,
        fit_s=time.perf_counter() - start,
        support_vectors=int(model.support_.size),
    )
