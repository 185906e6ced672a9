"""Figures 4.3-4.6 of the thesis redrawn from the sweep, with the thesis's numbers beside ours.

- 4.3: residual patterns of one episode (``carote contact show``'s residual figure);
- 4.4: cross-validation accuracy of the kept model per cell: (a) against N per h, (b) against h
  per N; ours (thesis protocol, and honest) solid, the thesis's Table 4.2 ``cv`` dashed;
- 4.5: the same for the test accuracy (Table 4.2 ``acc``), and the honest protocol's held-out
  course balanced accuracy;
- 4.6: the wavelet-packet tree of the best cell under the thesis protocol, with the leaves that
  FGM selected circled.

The thesis's figures carry no numbers of their own beyond Table 4.2, which is what is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from carote.contact.thesis_tables import thesis_best_cell
from carote.contact.wavelet_tree import leaf_nodes
from carote.experiments._io import save_figure

__all__ = ["FIGURES", "best_cell", "cell_value", "figure_4_3", "figure_4_6", "figure_accuracy"]

FIGURES = ("4.3", "4.4", "4.5", "4.6")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def cell_value(cell: dict[str, Any], protocol: str, what: str) -> float:
    """One number of a cell's kept model, in %; NaN when absent.

    ``what``: ``cv``, ``cv_balanced``, ``test``, ``test_balanced``, ``heldout`` or
    ``heldout_balanced``.
    """
    chosen = cell["protocols"][protocol]["chosen"]
    tests = chosen["tests"]
    value = {
        "cv": chosen.get("cv_accuracy"),
        "cv_balanced": chosen.get("cv_balanced_accuracy"),
        "test": tests.get("test", {}).get("accuracy"),
        "test_balanced": tests.get("test", {}).get("balanced_accuracy"),
        "heldout_balanced": tests.get("heldout", {}).get("balanced_accuracy"),
        "heldout": tests.get("heldout", {}).get("accuracy"),
    }[what]
    return float("nan") if value is None else 100.0 * float(value)


def best_cell(cells: Sequence[dict[str, Any]], protocol: str) -> dict[str, Any]:
    """The cell a protocol would report: thesis, best test accuracy; honest, best CV balanced."""
    if protocol == "thesis":
        return max(cells, key=lambda c: cell_value(c, "thesis", "test"))
    return max(cells, key=lambda c: cell_value(c, "honest", "cv_balanced"))


def figure_accuracy(cells: Sequence[dict[str, Any]], figure: str, path: Path) -> None:
    """Figure 4.4 (``cv``) or 4.5 (``test``): panel (a) against N per h, (b) against h per N."""
    plt = _pyplot()
    what = "cv" if figure == "4.4" else "test"
    honest_what = "cv_balanced" if figure == "4.4" else "heldout_balanced"
    exponents = sorted({int(c["N"]) for c in cells})
    heights = sorted({int(c["h"]) for c in cells})
    by = {(int(c["N"]), int(c["h"])): c for c in cells}
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharey=True)
    for column, (outer, inner, label) in enumerate(
        ((heights, exponents, "h"), (exponents, heights, "N"))
    ):
        for row, protocol in enumerate(("thesis", "honest")):
            ax = axes[row, column]
            colors = plt.cm.viridis(np.linspace(0, 0.9, len(outer)))
            for color, fixed in zip(colors, outer, strict=True):
                keys = [(x, fixed) if label == "h" else (fixed, x) for x in inner]
                ours = [
                    cell_value(by[k], protocol, what if protocol == "thesis" else honest_what)
                    if k in by
                    else np.nan
                    for k in keys
                ]
                ax.plot(inner, ours, "o-", color=color, label=f"{label}={fixed}")
                if protocol == "thesis":
                    thesis = []
                    for n, h in keys:
                        row_t = thesis_best_cell(n, h)
                        thesis.append(
                            row_t.cv_accuracy_pct if what == "cv" else row_t.test_accuracy_pct
                        )
                    ax.plot(inner, thesis, "--", color=color, alpha=0.6)
            ax.set_xlabel("N" if label == "h" else "h")
            name = {
                ("thesis", "cv"): "5-fold CV accuracy [%] (thesis protocol)",
                ("thesis", "test"): "test accuracy [%] (thesis protocol)",
                ("honest", "cv"): "grouped CV balanced accuracy [%] (honest)",
                ("honest", "test"): "held-out courses balanced accuracy [%] (honest)",
            }[(protocol, what)]
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=2)
    axes[0, 0].set_title("(a) against N, one curve per h (dashed: thesis Table 4.2)")
    axes[0, 1].set_title("(b) against h, one curve per N (dashed: thesis Table 4.2)")
    fig.suptitle(
        f"Figure 4.{'4' if figure == '4.4' else '5'}: "
        + ("cross-validation accuracy" if figure == "4.4" else "testing accuracy")
        + " - ours (solid) beside the thesis (dashed)"
    )
    save_figure(fig, path)
    plt.close(fig)


def figure_4_6(exponent: int, height: int, leaves: Sequence[int], path: Path, title: str) -> None:
    """The binary WPD tree of height h, the selected leaves (natural indices) circled."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(8, 0.35 * 2**height), 1.2 * height + 2))
    selected = {int(i) for i in leaves}
    for level in range(height + 1):
        count = 2**level
        y = height - level
        for j in range(count):
            x = (j + 0.5) / count
            if level < height:
                for child in (2 * j, 2 * j + 1):
                    ax.plot([x, (child + 0.5) / (2 * count)], [y, y - 1], color="0.7", lw=0.6)
            is_leaf = level == height
            chosen = is_leaf and j in selected
            ax.scatter(
                [x],
                [y],
                s=90 if chosen else 18,
                facecolors="none" if chosen else "0.3",
                edgecolors="red" if chosen else "0.3",
                linewidths=2.0 if chosen else 0.5,
                zorder=3,
            )
    bands = {leaf.natural_index: leaf.band for leaf in leaf_nodes(height)}
    chosen_bands = ", ".join(
        f"{bands[i][0] * 1000:.0f}-{bands[i][1] * 1000:.0f}" for i in sorted(selected)
    )
    ax.set_title(
        f"{title}\nN = {exponent}, h = {height}: {len(selected)} of {2**height} leaves selected "
        f"(red circles; bands at 1 kHz [Hz]: {chosen_bands})",
        fontsize=9,
    )
    ax.set_yticks(range(height + 1), [f"depth {height - y}" for y in range(height + 1)])
    ax.set_xticks([])
    save_figure(fig, path)
    plt.close(fig)


def figure_4_3(episode_path: Path, out: Path) -> list[Path]:
    """Residual patterns of one episode, via ``carote contact show``.

    Writes the residual figure and, where OpenGL renders, the image strip (3 frames); without
    an OpenGL platform only the residual figure.
    """
    from carote.datasets.episode_figure import show_episode
    from carote.errors import RenderingError

    try:
        return show_episode(episode_path, out, frames=3)
    except RenderingError:
        return sorted(out.glob(f"{episode_path.stem}_residuals.png"))
