"""Protocols of the contact sweep: the thesis's window split, the honest split, metrics, extras."""

from __future__ import annotations

import numpy as np
import pytest

from carote.contact.errors import ContactInputError
from carote.contact.extra_features import (
    extra_feature_names,
    flipper_extra_signals,
    signal_windows,
    window_extra_features,
)
from carote.contact.protocols import (
    choose_test_courses,
    honest_split,
    thesis_split,
    window_metrics,
)
from tests.test_contact_sweep_fixtures import synthetic_record


def _toy(count: int = 240) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    labels = np.where(rng.random(count) < 0.3, 1, -1)
    groups = np.array([f"{c}/{e}" for c in "abcd" for e in range(3) for _ in range(count // 12)])
    courses = np.array([g.split("/")[0] for g in groups])
    return labels, groups, courses


def test_thesis_split_is_a_random_70_30_partition_with_stratified_folds() -> None:
    labels, _, _ = _toy()
    split = thesis_split(labels, seed=3)
    assert split.train.size + split.test.size == labels.size
    assert np.intersect1d(split.train, split.test).size == 0
    assert split.test.size == round(0.3 * labels.size)
    assert len(split.folds) == 5
    assert split.heldout.size == 0
    for fit, val in split.folds:
        assert np.intersect1d(fit, val).size == 0
        assert fit.size + val.size == split.train.size
    capped = thesis_split(labels, seed=3, max_train=50, max_test=20)
    assert (capped.train.size, capped.test.size) == (50, 20)
    assert np.isin(capped.train, split.train).all()


def test_honest_split_holds_out_courses_and_never_splits_an_episode() -> None:
    labels, groups, courses = _toy()
    split = honest_split(labels, groups, courses, ("b",), seed=1)
    assert set(courses[split.heldout]) == {"b"}
    assert np.sum(courses == "b") == split.heldout.size
    assert "b" not in set(courses[split.train]) | set(courses[split.test])
    assert not set(groups[split.train]) & set(groups[split.test])
    assert set(courses[split.test]) == {"a", "c", "d"}  # one held-out episode per course
    for fit, val in split.folds:
        assert not set(groups[split.train][fit]) & set(groups[split.train][val])
    assert split.test_courses == ("b",)
    with pytest.raises(ContactInputError, match="not in the data"):
        honest_split(labels, groups, courses, ("z",))
    with pytest.raises(ContactInputError, match="no course is left"):
        honest_split(labels, groups, courses, ("a", "b", "c", "d"))


def test_choose_test_courses_is_seeded_and_leaves_a_training_course() -> None:
    names = ["flat", "step", "stairs", "rubble", "mixed"]
    first = choose_test_courses(names, 0.3, seed=0)
    assert first == choose_test_courses(list(reversed(names)), 0.3, seed=0)
    assert len(first) == 2
    assert set(first) < set(names)
    assert len(choose_test_courses(["a", "b"], 0.9)) == 1
    with pytest.raises(ContactInputError, match="at least 2 courses"):
        choose_test_courses(["a", "a"])


def test_window_metrics_on_a_hand_checked_example() -> None:
    truth = np.array([1, 1, -1, -1, -1, -1])
    guess = np.array([1, -1, -1, -1, -1, 1])
    score = np.array([0.9, 0.2, 0.1, 0.0, -0.5, 0.8])
    metrics = window_metrics(truth, guess, score)
    assert metrics["accuracy"] == pytest.approx(4 / 6)
    assert metrics["balanced_accuracy"] == pytest.approx(0.5 * (1 / 2 + 3 / 4))
    assert metrics["f1"] == pytest.approx(0.5)
    assert metrics["roc_auc"] == pytest.approx(7 / 8)  # 4 + 3 of 8 pairs ranked right
    assert (metrics["prior"], metrics["majority"]) == (pytest.approx(1 / 3), pytest.approx(2 / 3))
    assert np.isnan(window_metrics(truth[2:], guess[2:], score[2:])["roc_auc"])
    assert window_metrics(np.zeros(0), np.zeros(0))["count"] == 0.0


def test_extra_features_are_window_means_and_deviations_of_the_flipper_signals() -> None:
    record = synthetic_record(1, samples=600)
    signals = flipper_extra_signals(record, 2)  # front right: the right track
    assert np.array_equal(signals[:, 0], record.flipper_angle_rad[:, 2])
    assert np.array_equal(signals[:, 3], record.base_angular_velocity_radps[:, 1])
    assert np.array_equal(signals[:, 4], record.track_speed_mps[:, 1])
    windows = signal_windows(signals, np.array([0, 100, 344]), 256)
    assert windows.shape == (3, 256, 5)
    features = window_extra_features(windows)
    assert features.shape == (3, len(extra_feature_names()))
    assert features[1, 0] == pytest.approx(signals[100:356, 0].mean())
    assert features[2, 9] == pytest.approx(signals[344:600, 4].std())
    assert np.array_equal(window_extra_features(windows[1]), features[1:2])  # one window
    with pytest.raises(ContactInputError, match="run past"):
        signal_windows(signals, np.array([400]), 256)
    with pytest.raises(ContactInputError, match="flipper must be"):
        flipper_extra_signals(record, 4)
