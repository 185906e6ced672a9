"""Terrain-related per-window features beside the residual (issue 12 section 4; thesis 4.4).

The thesis concludes that "additional features, representing the properties of the terrain should
be also taken into account". These are signals every tracked robot measures: the flipper's angle
and rate (encoder), the base's roll and pitch rates (IMU) and the speed of the flipper's track
(odometry). Per window each signal gives its mean and its standard deviation over the span the
window covers.

:func:`window_extra_features` is a pure function of windows of those signals, so an online
detector that keeps the last L samples of them computes the same features as the training set.
:func:`flipper_extra_signals` gathers the signals of one flipper from an episode record.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from carote.contact.errors import ContactInputError
from carote.vehicles.episode import EpisodeRecord

__all__ = [
    "EXTRA_SIGNALS",
    "extra_feature_names",
    "flipper_extra_signals",
    "signal_windows",
    "window_extra_features",
]

FloatArray = npt.NDArray[np.float64]

#: The signals, in column order: flipper angle [rad], flipper rate [rad/s], base roll rate
#: (about the base's x axis) [rad/s], base pitch rate (about y) [rad/s], and the measured speed of
#: the flipper's track [m/s].
EXTRA_SIGNALS = (
    "flipper_angle_rad",
    "flipper_rate_radps",
    "base_roll_rate_radps",
    "base_pitch_rate_radps",
    "track_speed_mps",
)

#: Statistics per signal, in order.
STATISTICS = ("mean", "std")


def extra_feature_names() -> tuple[str, ...]:
    """Names of the columns of :func:`window_extra_features`: ``"<signal>_<statistic>"``."""
    return tuple(f"{name}_{stat}" for name in EXTRA_SIGNALS for stat in STATISTICS)


def flipper_extra_signals(record: EpisodeRecord, flipper: int) -> FloatArray:
    """The (n, 5) extra signals of flipper ``flipper`` (column order :data:`EXTRA_SIGNALS`).

    The flipper's track is the one on its side: left for the flippers named ``*_left`` (columns
    0 and 1 of the record's model order ``front_left, rear_left, front_right, rear_right``),
    right otherwise.

    Raises:
        ContactInputError: ``flipper`` is not 0..3.
    """
    if not 0 <= flipper < record.flipper_angle_rad.shape[1]:
        raise ContactInputError(
            f"flipper must be in 0..{record.flipper_angle_rad.shape[1] - 1}, got {flipper}"
        )
    names = record.flipper_names
    side = 1 if (names and names[flipper].endswith("_right")) or (not names and flipper >= 2) else 0
    return np.column_stack(
        [
            record.flipper_angle_rad[:, flipper],
            record.flipper_rate_radps[:, flipper],
            record.base_angular_velocity_radps[:, 0],
            record.base_angular_velocity_radps[:, 1],
            record.track_speed_mps[:, side],
        ]
    ).astype(np.float64)


def signal_windows(signals: npt.ArrayLike, starts: npt.ArrayLike, span: int) -> FloatArray:
    """Cut (M, span, k) windows out of (n, k) signals at sample indices ``starts``.

    Raises:
        ContactInputError: A window runs past the end of the signals, or the shapes are wrong.
    """
    values = np.asarray(signals, dtype=np.float64)
    first = np.asarray(starts, dtype=np.int64)
    if values.ndim != 2 or first.ndim != 1 or span < 1:
        raise ContactInputError(
            f"signals must be (n, k), starts (M,) and span >= 1, got shapes {values.shape}, "
            f"{first.shape} and span {span}"
        )
    if first.size and (first.min() < 0 or first.max() + span > values.shape[0]):
        raise ContactInputError(
            f"windows of {span} samples starting at {first.min()}..{first.max()} run past the "
            f"{values.shape[0]} samples of the signals"
        )
    windows: FloatArray = np.lib.stride_tricks.sliding_window_view(values, span, axis=0)[first]
    return np.ascontiguousarray(np.swapaxes(windows, 1, 2))


def window_extra_features(windows: npt.ArrayLike) -> FloatArray:
    """Mean and standard deviation of each signal over each window.

    Args:
        windows: (M, S, k) windows of the k extra signals (S samples each, any rate), e.g. from
            :func:`signal_windows`, or (S, k) for one window.

    Returns:
        (M, 2k) features, columns ``[mean_0, std_0, mean_1, std_1, ...]`` (names from
        :func:`extra_feature_names` for the k = 5 signals of :data:`EXTRA_SIGNALS`).

    Raises:
        ContactInputError: Wrong shape or non-finite values.
    """
    values = np.asarray(windows, dtype=np.float64)
    if values.ndim == 2:
        values = values[None]
    if values.ndim != 3 or values.shape[1] < 1:
        raise ContactInputError(f"windows must be (M, S, k) or (S, k), got shape {values.shape}")
    if not np.isfinite(values).all():
        raise ContactInputError("extra-signal windows hold NaN or infinite values")
    mean = values.mean(axis=1)  # (M, k)
    std = values.std(axis=1)
    features: FloatArray = np.stack([mean, std], axis=2).reshape(values.shape[0], -1)
    return features
