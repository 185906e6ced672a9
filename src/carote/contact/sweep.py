"""One (N, h) cell of Algorithm 1's sweep, under the thesis's and the honest protocol (issue 12).

For a window set of one N (:class:`carote.contact.dataset_windows.WindowSet`) and a height h:
the wavelet-packet features of every window (line 5), the two splits of
:mod:`carote.contact.protocols` (line 6), and for every B (multiples of the coefficients per
leaf, line 7) and C1 (lines 8-9): FGM on the training windows (line 10, ``extractIndices``),
the RBF SVM's (C, gamma) by k-fold validation on them (line 11, ``crossValid``,
:func:`carote.contact.rbf_grid.rbf_grid_search`) and its test (line 12). The thesis protocol
keeps the (B, C1) of the best *test* accuracy (line 13, the last of equal ones, as ``a >= acc``);
the honest one keeps the best validation balanced accuracy and only then reads its tests.

As in Algorithm 1, FGM selects on the whole training split, so the validation scores of either
protocol saw the selection; the honest protocol's test and held-out-course scores did not.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from carote.contact.dataset_windows import WindowSet
from carote.contact.errors import ContactInputError
from carote.contact.fgm_selector import FGMSelector
from carote.contact.protocols import ProtocolSplit, honest_split, thesis_split
from carote.contact.rbf_grid import Scoring, rbf_grid_search
from carote.contact.thesis_tables import thesis_b_multiples
from carote.contact.wavelet_packets import wavelet_packet_features, wavelet_packet_layout

__all__ = [
    "Selector",
    "SweepBudget",
    "SweepGrid",
    "cell_splits",
    "coarse_grid",
    "fgm_selector",
    "full_grid",
    "restrict",
    "run_cell",
    "selected_leaves",
    "selection_protocol",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BRule = Literal["powers_of_4", "thesis"]


def _powers_of_two(low: int, high: int, step: int) -> tuple[float, ...]:
    return tuple(2.0**e for e in range(low, high + 1, step))


@dataclass(frozen=True)
class SweepGrid:
    """The hyperparameter grid of a sweep.

    Attributes:
        name: ``"coarse"`` or ``"full"`` (or a test's own).
        fgm_c: C1 values (FGM).
        svm_c: C values (RBF SVM).
        gamma: gamma values (RBF SVM, on standardized columns).
        b_rule: ``"thesis"``: every multiple of Table 4.1's B range; ``"powers_of_4"``: the
            multiples 1, 4, 16, 64, ... of the coefficients per leaf inside that range (the
            exponent step 2 applied to B).
        max_b_values: Keep only the first (smallest) that many B values (None: all).
        folds: k.
        test_fraction: Test share p of the splits.
    """

    name: str
    fgm_c: tuple[float, ...]
    svm_c: tuple[float, ...]
    gamma: tuple[float, ...]
    b_rule: BRule = "powers_of_4"
    max_b_values: int | None = None
    folds: int = 5
    test_fraction: float = 0.3

    def b_values(self, exponent: int, height: int, per_leaf: int, features: int) -> tuple[int, ...]:
        """The B values of cell (N, h): multiples of ``per_leaf``, at most ``features``."""
        multiples = thesis_b_multiples(exponent, height)
        if self.b_rule == "powers_of_4":
            multiples = tuple(
                m for m in multiples if m & (m - 1) == 0 and (m.bit_length() - 1) % 2 == 0
            )
        values = sorted({min(m * per_leaf, features) for m in multiples})
        return tuple(values[: self.max_b_values] if self.max_b_values else values)


def coarse_grid() -> SweepGrid:
    """The default grid: exponent step 2 (C1 = 2^-5, 2^-3, .., 2^5; C, gamma = 2^-10, .., 2^10).

    B: the multiples 1 and 4 of the coefficients per leaf (powers of 4 in Table 4.1's range,
    the first two), to fit the 30-minute budget.
    """
    return SweepGrid(
        "coarse",
        _powers_of_two(-5, 5, 2),
        _powers_of_two(-10, 10, 2),
        _powers_of_two(-10, 10, 2),
        "powers_of_4",
        max_b_values=2,
    )


def full_grid() -> SweepGrid:
    """The thesis's grid: C1 = 2^-5..2^5, C and gamma = 2^-10..2^10 (step 1), all of Table 4.1's B."""
    return SweepGrid(
        "full",
        _powers_of_two(-5, 5, 1),
        _powers_of_two(-10, 10, 1),
        _powers_of_two(-10, 10, 1),
        "thesis",
    )


@dataclass(frozen=True)
class SweepBudget:
    """What bounds a cell's cost (the sweep's stated subsampling).

    Attributes:
        max_train: Training windows drawn per split (FGM and the SVM grid scale with it).
        max_test: Test windows drawn per test set.
        fgm_max_iterations: Cutting-plane iterations (subsets) per FGM fit.
        fgm_subproblem_tol: Relative duality-gap tolerance of FGM's MKL subproblems.
        seed: Seed of the splits and draws.
    """

    max_train: int | None = 240
    max_test: int | None = 1500
    fgm_max_iterations: int = 6
    fgm_subproblem_tol: float = 1e-3
    seed: int = 0

    def __post_init__(self) -> None:
        """Refuse a budget that no cell could run with (before any data is read).

        Raises:
            ContactInputError: Naming the field (and its command-line option) and the valid range.
        """
        for name, option, value in (
            ("max_train", "--max-train", self.max_train),
            ("max_test", "--max-test", self.max_test),
        ):
            if value is not None and not (isinstance(value, int) and value >= 2):
                raise ContactInputError(
                    f"{name} ({option}) must be an integer >= 2 windows or None, got {value!r}"
                )
        if not (isinstance(self.fgm_max_iterations, int) and self.fgm_max_iterations >= 1):
            raise ContactInputError(
                "fgm_max_iterations (--fgm-iterations) must be an integer >= 1, got "
                f"{self.fgm_max_iterations!r}"
            )
        if not 0.0 < self.fgm_subproblem_tol < 1.0:
            raise ContactInputError(
                f"fgm_subproblem_tol must be in (0, 1), got {self.fgm_subproblem_tol!r}"
            )
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ContactInputError(f"seed (--seed) must be an integer >= 0, got {self.seed!r}")


def cell_splits(
    windows: WindowSet, test_courses: Sequence[str], grid: SweepGrid, budget: SweepBudget
) -> tuple[ProtocolSplit, ProtocolSplit]:
    """The thesis split and the honest split of ``windows`` (same seeds for every h)."""
    thesis = thesis_split(
        windows.labels,
        budget.seed,
        test_fraction=grid.test_fraction,
        folds=grid.folds,
        max_train=budget.max_train,
        max_test=budget.max_test,
    )
    honest = honest_split(
        windows.labels,
        windows.groups,
        windows.courses,
        test_courses,
        budget.seed,
        test_fraction=grid.test_fraction,
        folds=grid.folds,
        max_train=budget.max_train,
        max_test=budget.max_test,
    )
    return thesis, honest


def selected_leaves(window_length: int, height: int, support: npt.ArrayLike) -> list[int]:
    """Natural indices of the leaves with at least one selected coefficient."""
    layout = wavelet_packet_layout(window_length, height)
    mask = np.asarray(support, dtype=bool)
    per_leaf = layout.coefficients_per_leaf
    chosen = mask.reshape(len(layout.leaves), per_leaf).any(axis=1)
    return [layout.leaves[p].natural_index for p in np.flatnonzero(chosen)]


#: A feature selector of the sweep: (B, C, X_train, y_train) -> (support mask, active subsets).
Selector = Callable[[int, float, FloatArray, IntArray], tuple[npt.NDArray[np.bool_], int]]


def fgm_selector(budget: SweepBudget) -> Selector:
    """FGM (Algorithm 1 line 10) with the budget's iteration cap and subproblem tolerance."""

    def select(
        subset_size: int, C: float, X: FloatArray, y: IntArray
    ) -> tuple[npt.NDArray[np.bool_], int]:
        selector = FGMSelector(
            subset_size,
            C,
            max_iterations=budget.fgm_max_iterations,
            subproblem_tol=budget.fgm_subproblem_tol,
        ).fit(X, y)
        return selector.get_support(), int(selector.n_active_subsets_)

    return select


def selection_protocol(
    split: ProtocolSplit,
    features: FloatArray,
    labels: IntArray,
    b_values: Sequence[int],
    c_values: Sequence[float],
    select: Selector,
    grid: SweepGrid,
    extras: FloatArray | None = None,
) -> dict[str, Any]:
    """Lines 8-17 of Algorithm 1 under one protocol: select, cross-validate, test, keep one.

    For every (B, C) a selection on the training windows, the RBF SVM grid on the selected
    columns (with ``extras`` appended, when given), its tests; the thesis protocol keeps the
    last best test accuracy (``a >= acc``), the honest one the best validation balanced accuracy.

    Returns:
        ``{"protocol", "scoring", "train_windows", "train_prior", "test_courses", "chosen",
        "chosen_support", "fit_s", "records"}``.
    """
    scoring: Scoring = "accuracy" if split.protocol == "thesis" else "balanced_accuracy"
    X_train, y_train = features[split.train], labels[split.train]
    sets = {"test": split.test}
    if split.heldout.size:
        sets["heldout"] = split.heldout
    records: list[dict[str, Any]] = []
    supports: list[IntArray] = []
    seen: dict[bytes, dict[str, Any]] = {}
    for subset_size in b_values:
        for c_value in c_values:
            start = time.perf_counter()
            support, active = select(int(subset_size), float(c_value), X_train, y_train)
            select_s = time.perf_counter() - start
            key = np.packbits(support).tobytes()
            if key not in seen:

                def columns(rows: IntArray, kept: npt.NDArray[np.bool_] = support) -> FloatArray:
                    chosen = features[np.ix_(rows, np.flatnonzero(kept))]
                    return chosen if extras is None else np.hstack([chosen, extras[rows]])

                found = rbf_grid_search(
                    columns(split.train),
                    y_train,
                    split.folds,
                    grid.svm_c,
                    grid.gamma,
                    {name: (columns(rows), labels[rows]) for name, rows in sets.items()},
                    scoring=scoring,
                )
                seen[key] = {
                    "C": found.C,
                    "gamma": found.gamma,
                    "cv_accuracy": found.cv_accuracy,
                    "cv_balanced_accuracy": found.cv_balanced_accuracy,
                    "tests": {k: dict(v) for k, v in found.tests.items()},
                    "svm_s": found.fit_s,
                    "support_vectors": found.support_vectors,
                }
            records.append(
                {
                    "B": int(subset_size),
                    "C1": float(c_value),
                    "selected": int(support.sum()),
                    "active_subsets": active,
                    "fgm_s": select_s,
                    **seen[key],
                }
            )
            supports.append(np.flatnonzero(support).astype(np.int64))
    if split.protocol == "thesis":  # line 13: a >= acc keeps the last of equal test accuracies
        accuracies = [r["tests"]["test"]["accuracy"] for r in records]
        best = len(accuracies) - 1 - int(np.argmax(accuracies[::-1]))
    else:
        best = int(np.argmax([r["cv_balanced_accuracy"] for r in records]))
    return {
        "protocol": split.protocol,
        "scoring": scoring,
        "train_windows": int(split.train.size),
        "train_prior": float(np.mean(y_train == 1)),
        "test_courses": list(split.test_courses),
        "chosen": dict(records[best]),
        "chosen_support": supports[best].tolist(),
        "fit_s": float(sum(r["fgm_s"] for r in records))
        + float(sum(v["svm_s"] for v in seen.values())),
        "records": records,
    }


def restrict(
    windows: WindowSet, splits: Sequence[ProtocolSplit]
) -> tuple[WindowSet, tuple[ProtocolSplit, ...]]:
    """Keep only the windows some split uses, with the splits' indices remapped to them.

    The splits of a window set do not depend on h, so the sweep draws them once per N and
    sends each (N, h) task this smaller set.
    """
    used = np.unique(np.concatenate([s for p in splits for s in (p.train, p.test, p.heldout)]))
    position = np.full(windows.size, -1, dtype=np.int64)
    position[used] = np.arange(used.size)
    remapped = tuple(
        ProtocolSplit(
            p.protocol,
            position[p.train],
            position[p.test],
            position[p.heldout],
            p.folds,
            p.test_courses,
        )
        for p in splits
    )
    return windows.take(used), remapped


def run_cell(
    windows: WindowSet,
    height: int,
    grid: SweepGrid,
    budget: SweepBudget,
    splits: Sequence[ProtocolSplit],
) -> dict[str, Any]:
    """Both protocols on cell (N = ``windows.exponent``, h = ``height``); a JSON-ready dict.

    Returns:
        ``{"N", "h", "coefficients_per_leaf", "features", "windows", "prior", "B_values",
        "wpd_s_per_window", "protocols": {"thesis": ..., "honest": ...}, "selected_leaves"}``
        where each protocol holds the chosen (B, C1, C, gamma), its validation and test metrics
        (``tests.test``, and ``tests.heldout`` for the honest one), the selected features and
        active subsets, the fit time and every (B, C1) record.
    """
    start = time.perf_counter()
    cpu_start = time.process_time()
    length = windows.windows.shape[1]
    layout = wavelet_packet_layout(length, height)
    used = np.unique(np.concatenate([s for p in splits for s in (p.train, p.test, p.heldout)]))
    features = np.zeros((windows.size, layout.n_features))
    wpd_start = time.perf_counter()
    features[used] = wavelet_packet_features(windows.windows[used], height)
    wpd_s = (time.perf_counter() - wpd_start) / max(used.size, 1)
    b_values = grid.b_values(
        windows.exponent, height, layout.coefficients_per_leaf, layout.n_features
    )
    select = fgm_selector(budget)
    protocols = {
        split.protocol: selection_protocol(
            split, features, windows.labels, b_values, grid.fgm_c, select, grid
        )
        for split in splits
    }
    leaves = {
        name: selected_leaves(
            length, height, np.isin(np.arange(layout.n_features), p["chosen_support"])
        )
        for name, p in protocols.items()
    }
    return {
        "N": windows.exponent,
        "h": height,
        "coefficients_per_leaf": layout.coefficients_per_leaf,
        "features": layout.n_features,
        "windows": windows.size,
        "prior": windows.prior,
        "B_values": list(b_values),
        "wpd_s_per_window": wpd_s,
        "grid": asdict(grid),
        "budget": asdict(budget),
        "windows_used": int(used.size),
        "protocols": protocols,
        "selected_leaves": leaves,
        "cell_s": time.perf_counter() - start,
        "cell_cpu_s": time.process_time() - cpu_start,
    }
