"""The baselines beside WPD + FGM + RBF SVM, on the same windows and splits (issue 12 section 4).

Every model runs under both protocols of :mod:`carote.contact.protocols` with the split's folds:

- ``peak_threshold`` / ``energy_threshold``: a threshold on max |r| or on the mean r^2 of the raw
  window (:class:`carote.contact.WindowThresholdClassifier`), nothing to choose;
- ``l1_rbf_svm``: L1-penalized squared-hinge ``LinearSVC`` keeping at most B features (the largest
  |w_j|), then the RBF SVM grid; (B, C_l1) over the same B and C1 grids as FGM;
- ``rbf_svm_all``: the RBF SVM grid on every WPD feature;
- ``hist_gradient_boosting``: ``HistGradientBoostingClassifier`` on every WPD feature, a small grid
  (learning rate x leaves) chosen on the folds;
- ``fgm_rbf_svm``: the thesis's model (as in the sweep's cell);
- ``fgm_rbf_svm_extras``: the same with the terrain features of
  :mod:`carote.contact.extra_features` appended to the FGM selection before the RBF SVM;
- ``rbf_svm_extras_only`` and ``hist_gradient_boosting_extras``: the extras alone, and gradient
  boosting on WPD features plus extras.

Models with a choice follow the protocol's rule (thesis: the test split; honest: the folds).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from sklearn.ensemble import HistGradientBoostingClassifier  # type: ignore[import-untyped]
from sklearn.exceptions import ConvergenceWarning  # type: ignore[import-untyped]
from sklearn.feature_selection import SelectFromModel  # type: ignore[import-untyped]
from sklearn.metrics import balanced_accuracy_score  # type: ignore[import-untyped]
from sklearn.preprocessing import StandardScaler  # type: ignore[import-untyped]
from sklearn.svm import LinearSVC  # type: ignore[import-untyped]

from carote.contact.dataset_windows import WindowSet
from carote.contact.protocols import ProtocolSplit, window_metrics
from carote.contact.sweep import (
    Selector,
    SweepBudget,
    SweepGrid,
    fgm_selector,
    selection_protocol,
)
from carote.contact.wavelet_packets import wavelet_packet_features, wavelet_packet_layout
from carote.contact.window_threshold import WindowThresholdClassifier

__all__ = ["BASELINES", "l1_selector", "run_baselines"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: The rows of the baseline table, in order.
BASELINES = (
    "peak_threshold",
    "energy_threshold",
    "l1_rbf_svm",
    "rbf_svm_all",
    "hist_gradient_boosting",
    "fgm_rbf_svm",
    "fgm_rbf_svm_extras",
    "rbf_svm_extras_only",
    "hist_gradient_boosting_extras",
)

#: HistGradientBoosting grid: (learning rate, max leaf nodes).
HGB_GRID = ((0.05, 15), (0.05, 31), (0.2, 15), (0.2, 31))


def _l1_fit(X: FloatArray, y: IntArray, subset_size: int, C: float) -> Any:
    return SelectFromModel(
        LinearSVC(
            penalty="l1", loss="squared_hinge", dual=False, C=C, max_iter=5000, random_state=0
        ),
        max_features=subset_size,
        threshold=-np.inf,
    ).fit(X, y)


def _balanced(truth: IntArray, guess: IntArray) -> float:
    """Balanced accuracy; plain accuracy when the fold holds one class only."""
    if np.unique(truth).size < 2:
        return float(np.mean(guess == truth))
    return float(balanced_accuracy_score(truth, guess))


def l1_selector() -> Selector:
    """At most B features by |w| of an L1 squared-hinge LinearSVC with C = C_l1 (standardized)."""

    def select(
        subset_size: int, C: float, X: FloatArray, y: IntArray
    ) -> tuple[npt.NDArray[np.bool_], int]:
        scaled = StandardScaler().fit_transform(X)
        with warnings.catch_warnings():  # an unconverged L1 fit still ranks the features
            warnings.simplefilter("ignore", ConvergenceWarning)
            model = _l1_fit(scaled, y, subset_size, C)
        support: npt.NDArray[np.bool_] = model.get_support()
        nonzero = np.abs(model.estimator_.coef_.ravel()) > 0.0
        support &= nonzero
        if not support.any():  # an all-zero w: keep the largest |w| anyway
            support[int(np.argmax(np.abs(model.estimator_.coef_.ravel())))] = True
        return support, 0

    return select


def _fixed(support: npt.NDArray[np.bool_]) -> Selector:
    """A selector that always returns ``support`` (no selection)."""

    def select(
        subset_size: int, C: float, X: FloatArray, y: IntArray
    ) -> tuple[npt.NDArray[np.bool_], int]:
        del subset_size, C, X, y
        return support, 0

    return select


def _scored(
    model: Any, split: ProtocolSplit, X: FloatArray, y: IntArray
) -> dict[str, dict[str, float]]:
    tests = {"test": split.test}
    if split.heldout.size:
        tests["heldout"] = split.heldout
    out = {}
    for name, rows in tests.items():
        score = model.decision_function(X[rows])
        out[name] = window_metrics(y[rows], model.predict(X[rows]), score)
    return out


def _threshold(
    statistic: str, split: ProtocolSplit, windows: FloatArray, y: IntArray
) -> dict[str, Any]:
    start = time.perf_counter()
    train_rows = split.train
    cv = []
    for fit_rows, val_rows in split.folds:
        fitted = WindowThresholdClassifier(statistic).fit(  # type: ignore[arg-type]
            windows[train_rows[fit_rows]], y[train_rows[fit_rows]]
        )
        truth = y[train_rows[val_rows]]
        guess = fitted.predict(windows[train_rows[val_rows]])
        cv.append((float(np.mean(guess == truth)), _balanced(truth, guess)))
    model = WindowThresholdClassifier(statistic).fit(windows[train_rows], y[train_rows])  # type: ignore[arg-type]
    chosen = {
        "threshold": model.threshold_,
        "cv_accuracy": float(np.mean([a for a, _ in cv])),
        "cv_balanced_accuracy": float(np.mean([b for _, b in cv])),
        "tests": _scored(model, split, windows, y),
        "selected": 1,
    }
    return {"chosen": chosen, "fit_s": time.perf_counter() - start}


def _boosting(split: ProtocolSplit, X: FloatArray, y: IntArray) -> dict[str, Any]:
    start = time.perf_counter()
    train_rows = split.train
    rows: list[dict[str, Any]] = []
    for rate, leaves in HGB_GRID:
        accuracy, balanced = [], []
        for fit_rows, val_rows in split.folds:
            model = HistGradientBoostingClassifier(
                learning_rate=rate, max_leaf_nodes=leaves, random_state=0
            ).fit(X[train_rows[fit_rows]], y[train_rows[fit_rows]])
            truth = y[train_rows[val_rows]]
            guess = model.predict(X[train_rows[val_rows]])
            accuracy.append(float(np.mean(guess == truth)))
            balanced.append(_balanced(truth, guess))
        model = HistGradientBoostingClassifier(
            learning_rate=rate, max_leaf_nodes=leaves, random_state=0
        ).fit(X[train_rows], y[train_rows])
        rows.append(
            {
                "learning_rate": rate,
                "max_leaf_nodes": leaves,
                "cv_accuracy": float(np.mean(accuracy)),
                "cv_balanced_accuracy": float(np.mean(balanced)),
                "tests": _scored(model, split, X, y),
                "selected": int(X.shape[1]),
            }
        )
    if split.protocol == "thesis":
        values = [r["tests"]["test"]["accuracy"] for r in rows]
        best = len(values) - 1 - int(np.argmax(values[::-1]))
    else:
        best = int(np.argmax([r["cv_balanced_accuracy"] for r in rows]))
    return {"chosen": rows[best], "fit_s": time.perf_counter() - start, "records": rows}


def run_baselines(
    windows: WindowSet,
    height: int,
    grid: SweepGrid,
    budget: SweepBudget,
    splits: Sequence[ProtocolSplit],
    models: Sequence[str] = BASELINES,
) -> dict[str, dict[str, Any]]:
    """Every model of :data:`BASELINES` in ``models`` under every split; JSON-ready.

    Returns:
        ``{model: {protocol: {"chosen": {... "tests": {"test": metrics, "heldout": ...}},
        "fit_s": s}}}``.
    """
    length = windows.windows.shape[1]
    layout = wavelet_packet_layout(length, height)
    features = wavelet_packet_features(windows.windows, height)
    with_extras = np.hstack([features, windows.extras])
    b_values = grid.b_values(
        windows.exponent, height, layout.coefficients_per_leaf, layout.n_features
    )
    labels = windows.labels
    everything = np.ones(layout.n_features, dtype=bool)
    fgm = fgm_selector(budget)
    remembered: dict[tuple[str, int, float], tuple[npt.NDArray[np.bool_], int]] = {}

    def cached_fgm(protocol: str) -> Selector:
        # fgm_rbf_svm and fgm_rbf_svm_extras select on the same windows: run FGM once.
        def select(
            subset_size: int, C: float, X: FloatArray, y: IntArray
        ) -> tuple[npt.NDArray[np.bool_], int]:
            key = (protocol, subset_size, C)
            if key not in remembered:
                remembered[key] = fgm(subset_size, C, X, y)
            return remembered[key]

        return select

    results: dict[str, dict[str, Any]] = {}
    for name in models:
        per_protocol: dict[str, Any] = {}
        for split in splits:
            if name in ("peak_threshold", "energy_threshold"):
                per_protocol[split.protocol] = _threshold(
                    name.split("_")[0], split, windows.windows, labels
                )
            elif name == "hist_gradient_boosting":
                per_protocol[split.protocol] = _boosting(split, features, labels)
            elif name == "hist_gradient_boosting_extras":
                per_protocol[split.protocol] = _boosting(split, with_extras, labels)
            elif name == "rbf_svm_all":
                per_protocol[split.protocol] = selection_protocol(
                    split,
                    features,
                    labels,
                    [layout.n_features],
                    [1.0],
                    _fixed(everything),
                    grid,
                )
            elif name == "rbf_svm_extras_only":
                empty = np.zeros(layout.n_features, dtype=bool)
                per_protocol[split.protocol] = selection_protocol(
                    split,
                    features,
                    labels,
                    [0],
                    [1.0],
                    _fixed(empty),
                    grid,
                    extras=windows.extras,
                )
            elif name in ("fgm_rbf_svm", "fgm_rbf_svm_extras", "l1_rbf_svm"):
                select = l1_selector() if name == "l1_rbf_svm" else cached_fgm(split.protocol)
                per_protocol[split.protocol] = selection_protocol(
                    split,
                    features,
                    labels,
                    b_values,
                    grid.fgm_c,
                    select,
                    grid,
                    extras=windows.extras if name.endswith("_extras") else None,
                )
            else:
                raise KeyError(f"unknown baseline {name!r}; valid: {', '.join(BASELINES)}")
            per_protocol[split.protocol].pop("records", None)
            per_protocol[split.protocol].pop("chosen_support", None)
        results[name] = per_protocol
    return results
