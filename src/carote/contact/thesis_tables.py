"""The thesis's numbers for chapter 4.3, transcribed: Tables 4.1, 4.2 and 4.3.

``tests/test_contact_sweep_tables.py`` checks the transcription against ``../shared/thesis.txt``
when that file is present. The thesis gives no separate data behind Figures 4.4 and 4.5: their
curves are Table 4.2's ``cv`` and ``acc`` columns per (N, h), which is how they are redrawn.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "TABLE_4_1",
    "TABLE_4_2",
    "TABLE_4_3",
    "ThesisBestCell",
    "thesis_b_multiples",
    "thesis_best_cell",
    "thesis_selected_features",
]

#: Table 4.1 ("Data-set organization"): (N, h, #f coefficients per leaf, #n leaves, windows in
#: the data set, feature dimension, B as MATLAB's start:step:stop).
TABLE_4_1: tuple[tuple[int, int, int, int, int, int, str], ...] = (
    (5, 3, 11, 8, 3878, 88, "11:11:22"),
    (5, 4, 10, 16, 3878, 160, "10:10:40"),
    (5, 5, 9, 32, 3878, 288, "9:9:72"),
    (5, 6, 9, 64, 3878, 576, "9:9:162"),
    (5, 7, 9, 128, 3878, 1152, "9:9:234"),
    (5, 8, 9, 256, 3878, 2304, "9:9:576"),
    (5, 9, 9, 512, 3878, 4608, "9:9:1530"),
    (6, 3, 15, 8, 2279, 120, "15:15:30"),
    (6, 4, 12, 16, 2279, 192, "12:12:48"),
    (6, 5, 10, 32, 2279, 320, "10:10:100"),
    (6, 6, 9, 64, 2279, 576, "9:9:189"),
    (6, 7, 9, 128, 2279, 1152, "9:9:288"),
    (6, 8, 9, 256, 2279, 2304, "9:9:576"),
    (6, 9, 9, 512, 2279, 4608, "9:9:1530"),
    (7, 3, 23, 8, 1466, 184, "23:23:46"),
    (7, 4, 16, 16, 1466, 256, "16:16:64"),
    (7, 5, 12, 32, 1466, 384, "12:12:60"),
    (7, 6, 10, 64, 1466, 640, "10:10:120"),
    (7, 7, 9, 128, 1466, 1152, "9:9:297"),
    (7, 8, 9, 256, 1466, 2304, "9:9:576"),
    (7, 9, 9, 512, 1466, 4608, "9:9:1530"),
    (8, 3, 39, 8, 1028, 312, "39:39:78"),
    (8, 4, 24, 16, 1028, 384, "24:24:48"),
    (8, 5, 16, 32, 1028, 512, "16:16:128"),
    (8, 6, 12, 64, 1028, 768, "12:12:144"),
    (8, 7, 10, 128, 1028, 1280, "10:10:390"),
    (8, 8, 9, 256, 1028, 2304, "9:9:288"),
    (8, 9, 9, 512, 1028, 4608, "9:9:576"),
    (9, 3, 71, 8, 617, 568, "71:71:142"),
    (9, 4, 40, 16, 617, 640, "40:40:80"),
    (9, 5, 24, 32, 617, 768, "24:24:120"),
    (9, 6, 16, 64, 617, 1024, "16:16:96"),
    (9, 7, 12, 128, 617, 1536, "12:12:144"),
    (9, 8, 10, 256, 617, 2560, "10:10:270"),
    (9, 9, 9, 512, 617, 4608, "9:9:477"),
)


@dataclass(frozen=True)
class ThesisBestCell:
    """One row of Table 4.2 ("Best parameters").

    Attributes:
        exponent: N (window of 2^N samples).
        height: h.
        test_accuracy_pct: ``acc``, test accuracy of the model kept [%].
        cv_accuracy_pct: ``cv``, its 5-fold cross-validation accuracy [%].
        log2_c: alpha_2, the RBF SVM's C = 2^alpha_2.
        log2_gamma: alpha_3, its gamma = 2^alpha_3.
        subset_size: B.
        fgm_c: C1, FGM's regularization.
    """

    exponent: int
    height: int
    test_accuracy_pct: float
    cv_accuracy_pct: float
    log2_c: float
    log2_gamma: float
    subset_size: int
    fgm_c: float


#: Table 4.2, in the thesis's row order.
TABLE_4_2: tuple[ThesisBestCell, ...] = (
    ThesisBestCell(5, 3, 81.05, 79.98, 0, -2, 22, 32),
    ThesisBestCell(5, 4, 80.38, 80.96, 1, -3, 30, 32),
    ThesisBestCell(5, 5, 80.05, 79.96, 2, -4, 54, 4),
    ThesisBestCell(5, 6, 80.27, 80.91, -1, -2, 45, 0.125),
    ThesisBestCell(5, 7, 81.01, 79.88, 3, 3, 63, 8),
    ThesisBestCell(5, 8, 80.84, 80.47, 10, 9, 27, 32),
    ThesisBestCell(5, 9, 80.71, 80.47, 4, -1, 72, 16),
    ThesisBestCell(6, 3, 83.11, 81.13, 0, -3, 15, 32),
    ThesisBestCell(6, 4, 82.49, 81.30, 2, -4, 12, 0.0313),
    ThesisBestCell(6, 5, 82.39, 81.08, 2, -5, 10, 0.0313),
    ThesisBestCell(6, 6, 82.81, 81.21, -1, 10, 81, 32),
    ThesisBestCell(6, 7, 82.91, 81.17, 2, 3, 117, 8),
    ThesisBestCell(6, 8, 82.96, 81.08, 2, -4, 279, 0.125),
    ThesisBestCell(6, 9, 83.06, 81.07, 4, -3, 63, 0.0313),
    ThesisBestCell(7, 3, 82.64, 82.12, 2, -4, 23, 0.0313),
    ThesisBestCell(7, 4, 82.48, 82.74, 1, -4, 32, 32),
    ThesisBestCell(7, 5, 81.52, 81.65, 9, -9, 12, 32),
    ThesisBestCell(7, 6, 83.43, 81.10, 10, 10, 30, 32),
    ThesisBestCell(7, 7, 83.43, 81.10, 10, -10, 27, 32),
    ThesisBestCell(7, 8, 82.63, 81.90, -1, 8, 99, 0.0625),
    ThesisBestCell(7, 9, 82.58, 81.60, 8, 4, 459, 8),
    ThesisBestCell(8, 3, 83.63, 84.43, 1, -5, 39, 0.0625),
    ThesisBestCell(8, 4, 83.18, 83.75, 1, -5, 24, 0.0313),
    ThesisBestCell(8, 5, 84.31, 82.87, 2, -6, 32, 0.5),
    ThesisBestCell(8, 6, 82.5, 81.71, 1, -5, 12, 0.125),
    ThesisBestCell(8, 7, 82.72, 82.19, 7, -10, 30, 0.5),
    ThesisBestCell(8, 8, 82.95, 82.78, 3, -9, 252, 32),
    ThesisBestCell(8, 9, 83.62, 84.40, 4, -3, 207, 0.5),
    ThesisBestCell(9, 3, 81.88, 82, -1, -6, 71, 0.0313),
    ThesisBestCell(9, 4, 83.01, 83.79, 2, -6, 40, 0.125),
    ThesisBestCell(9, 5, 77.35, 83.95, 1, -6, 24, 8),
    ThesisBestCell(9, 6, 81.50, 81.36, 1, -6, 16, 0.625),
    ThesisBestCell(9, 7, 83.01, 81.36, 1, -7, 108, 0.5),
    ThesisBestCell(9, 8, 79.24, 81.84, 10, 7, 160, 32),
    ThesisBestCell(9, 9, 78.11, 81.52, 3, -7, 63, 0.0312),
)
#: Table 4.3 ("Number of features selected out of total"): (N, h, selected, total).
TABLE_4_3: tuple[tuple[int, int, int, int], ...] = (
    (5, 3, 33, 88),
    (6, 3, 30, 120),
    (7, 3, 46, 184),
    (8, 3, 112, 312),
    (9, 3, 142, 568),
    (5, 4, 40, 160),
    (6, 4, 24, 192),
    (7, 4, 80, 256),
    (8, 4, 72, 384),
    (9, 4, 120, 640),
    (5, 5, 45, 288),
    (6, 5, 30, 320),
    (7, 5, 36, 384),
    (8, 5, 96, 512),
    (9, 5, 120, 768),
    (5, 6, 36, 576),
    (6, 6, 108, 576),
    (7, 6, 70, 640),
    (8, 6, 36, 768),
    (9, 6, 80, 1024),
    (5, 7, 27, 1152),
    (6, 7, 81, 1152),
    (7, 7, 63, 1152),
    (8, 7, 60, 1280),
    (9, 7, 264, 1536),
    (5, 8, 27, 2304),
    (6, 8, 27, 2304),
    (7, 8, 63, 2304),
    (8, 8, 432, 2304),
    (9, 8, 420, 2560),
    (5, 9, 63, 4608),
    (6, 9, 45, 4608),
    (7, 9, 387, 4608),
    (8, 9, 81, 4608),
    (9, 9, 162, 4608),
)


def thesis_best_cell(exponent: int, height: int) -> ThesisBestCell:
    """Table 4.2's row for (N, h); KeyError when (N, h) is outside 5..9 x 3..9."""
    for row in TABLE_4_2:
        if (row.exponent, row.height) == (exponent, height):
            return row
    raise KeyError(f"Table 4.2 has no row N = {exponent}, h = {height} (N in 5..9, h in 3..9)")


def thesis_selected_features(exponent: int, height: int) -> tuple[int, int]:
    """Table 4.3's (selected, total) features for (N, h); KeyError outside the grid."""
    for n, h, selected, total in TABLE_4_3:
        if (n, h) == (exponent, height):
            return selected, total
    raise KeyError(f"Table 4.3 has no cell N = {exponent}, h = {height} (N in 5..9, h in 3..9)")


def thesis_b_multiples(exponent: int, height: int) -> tuple[int, ...]:
    """Table 4.1's B range for (N, h) as multiples of the coefficients per leaf #f.

    ``"16:16:128"`` (N = 8, h = 5) gives 1..8: B = 16, 32, ..., 128.
    """
    for n, h, _f, _n, _windows, _dim, b_range in TABLE_4_1:
        if (n, h) == (exponent, height):
            start, step, stop = (int(part) for part in b_range.split(":"))
            return tuple(value // start for value in range(start, stop + 1, step))
    raise KeyError(f"Table 4.1 has no row N = {exponent}, h = {height} (N in 5..9, h in 3..9)")
