"""Labelled residual windows of a whole dataset, with where each window came from (thesis 4.3).

Algorithm 1's ``createDataSet(r[n], l[n], N)`` (line 4) for every episode of a dataset and every
flipper: :func:`carote.contact.window_residual` on each flipper's residual channel and its
debounced contact tags, and beside each window the episode (for splits grouped by episode), the
course (for splits by terrain), the flipper, and the extra terrain features of
:mod:`carote.contact.extra_features` over the same span.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from carote.contact.errors import ContactInputError
from carote.contact.extra_features import (
    extra_feature_names,
    flipper_extra_signals,
    signal_windows,
    window_extra_features,
)
from carote.contact.windows import window_residual
from carote.vehicles.episode import EpisodeRecord

__all__ = ["WindowSet", "concatenate_window_sets", "episode_window_set"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class WindowSet:
    """M labelled windows of the residual and their origin.

    Attributes:
        windows: (M, L) residual samples [N m], L = 2^N (after decimation).
        labels: (M,) +1 contact, -1 no contact.
        contact_fraction: (M,) mean contact tag over each window.
        groups: (M,) episode key of each window (``DatasetEpisode.group``).
        courses: (M,) course name of each window.
        flippers: (M,) flipper column 0..3 of each window.
        starts: (M,) first sample of each window in its episode (recording rate).
        extras: (M, 10) extra features (:func:`carote.contact.extra_features.extra_feature_names`).
        exponent: N.
        hop: Hop between windows [decimated samples].
        decimation: Decimation factor from the recording rate.
        threshold: Label threshold on the mean tag.
    """

    windows: FloatArray
    labels: IntArray
    contact_fraction: FloatArray
    groups: npt.NDArray[np.str_]
    courses: npt.NDArray[np.str_]
    flippers: IntArray
    starts: IntArray
    extras: FloatArray
    exponent: int
    hop: int
    decimation: int
    threshold: float

    @property
    def size(self) -> int:
        """Number of windows M."""
        return int(self.labels.size)

    @property
    def prior(self) -> float:
        """Fraction of contact windows."""
        return float(np.mean(self.labels == 1)) if self.labels.size else 0.0

    @property
    def extra_names(self) -> tuple[str, ...]:
        """Column names of :attr:`extras`."""
        return extra_feature_names()

    def take(self, index: npt.ArrayLike) -> WindowSet:
        """The windows at ``index`` (an integer or boolean index array)."""
        chosen = np.asarray(index)
        return WindowSet(
            windows=self.windows[chosen],
            labels=self.labels[chosen],
            contact_fraction=self.contact_fraction[chosen],
            groups=self.groups[chosen],
            courses=self.courses[chosen],
            flippers=self.flippers[chosen],
            starts=self.starts[chosen],
            extras=self.extras[chosen],
            exponent=self.exponent,
            hop=self.hop,
            decimation=self.decimation,
            threshold=self.threshold,
        )


def episode_window_set(
    record: EpisodeRecord,
    exponent: int,
    *,
    group: str,
    course: str,
    hop: int | None = None,
    decimation: int = 1,
    threshold: float = 0.5,
    flippers: Sequence[int] | None = None,
) -> WindowSet:
    """The windows of every flipper of one episode (hop default L/4, see ``window_residual``).

    Raises:
        ContactInputError: The record has no residual (NaN: recorded without an observer), or
            is too short for one window.
    """
    if not np.isfinite(record.residual_nm).all():
        raise ContactInputError(
            f"episode {group} ({course}) has no observer residual (NaN in residual_nm); record the "
            "dataset with an observer"
        )
    columns = range(record.residual_nm.shape[1]) if flippers is None else flippers
    parts = []
    for flipper in columns:
        cut = window_residual(
            record.residual_nm[:, flipper],
            record.contact[:, flipper].astype(np.float64),
            exponent,
            hop=hop,
            decimation=decimation,
            threshold=threshold,
        )
        span = (2**exponent) * decimation
        keep = cut.starts + span <= record.samples  # decimation may round the last span past
        extras = window_extra_features(
            signal_windows(flipper_extra_signals(record, flipper), cut.starts[keep], span)
        )
        count = int(keep.sum())
        parts.append(
            WindowSet(
                windows=cut.windows[keep],
                labels=cut.labels[keep],
                contact_fraction=cut.contact_fraction[keep],
                groups=np.full(count, group),
                courses=np.full(count, course),
                flippers=np.full(count, flipper, dtype=np.int64),
                starts=cut.starts[keep],
                extras=extras,
                exponent=exponent,
                hop=cut.hop,
                decimation=decimation,
                threshold=threshold,
            )
        )
    return concatenate_window_sets(parts)


def concatenate_window_sets(parts: Iterable[WindowSet]) -> WindowSet:
    """One set of the windows of ``parts`` (same N, hop, decimation and threshold).

    Raises:
        ContactInputError: No part, or parts cut with different settings.
    """
    items = list(parts)
    if not items:
        raise ContactInputError("no windows to concatenate (no episode, or no flipper)")
    first = items[0]
    settings = (first.exponent, first.hop, first.decimation, first.threshold)
    for item in items[1:]:
        if (item.exponent, item.hop, item.decimation, item.threshold) != settings:
            raise ContactInputError(
                "window sets cut with different (N, hop, decimation, threshold): "
                f"{settings} and {(item.exponent, item.hop, item.decimation, item.threshold)}"
            )
    return WindowSet(
        windows=np.concatenate([i.windows for i in items]),
        labels=np.concatenate([i.labels for i in items]),
        contact_fraction=np.concatenate([i.contact_fraction for i in items]),
        groups=np.concatenate([i.groups for i in items]),
        courses=np.concatenate([i.courses for i in items]),
        flippers=np.concatenate([i.flippers for i in items]),
        starts=np.concatenate([i.starts for i in items]),
        extras=np.concatenate([i.extras for i in items]),
        exponent=first.exponent,
        hop=first.hop,
        decimation=first.decimation,
        threshold=first.threshold,
    )
