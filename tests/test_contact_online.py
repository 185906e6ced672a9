"""The online ContactDetector: sample by sample, it gives the batch pipeline's answers."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression

from carote.contact import (
    ContactDetector,
    ContactInputError,
    RBFSVMScorer,
    block_mean,
    calibrate_logistic,
    fgm_rbf_svm,
    synthetic_residual,
    wavelet_packet_features,
    window_residual,
)

EXPONENT, HEIGHT = 6, 3


@pytest.fixture(scope="module")
def model() -> object:
    episode = synthetic_residual(60.0, seed=0)
    windows = window_residual(episode.residual, episode.tags, EXPONENT, hop=16)
    features = wavelet_packet_features(windows.windows, HEIGHT)
    return fgm_rbf_svm(8, 0.1, gamma=1.0 / 30.0).fit(features, windows.labels)


def _batch_decisions(model: object, residual: np.ndarray) -> np.ndarray:
    windows = window_residual(residual, np.zeros_like(residual), EXPONENT, hop=1)
    return model.decision_function(wavelet_packet_features(windows.windows, HEIGHT))  # type: ignore[attr-defined]


def test_numpy_scorer_equals_the_pipeline(model: object) -> None:
    episode = synthetic_residual(10.0, seed=3)
    windows = window_residual(episode.residual, episode.tags, EXPONENT, hop=8)
    features = wavelet_packet_features(windows.windows, HEIGHT)
    np.testing.assert_allclose(
        RBFSVMScorer(model)(features),
        model.decision_function(features),  # type: ignore[attr-defined]
        atol=1e-10,
    )


def test_sample_by_sample_equals_the_batch_windows(model: object) -> None:
    """Two flippers, one fed the reversed signal: each gets its own window's decision."""
    residual = synthetic_residual(5.0, seed=1).residual
    other = residual[::-1].copy()
    detector = ContactDetector(model, exponent=EXPONENT, height=HEIGHT, n_flippers=2)
    decisions = []
    for k in range(residual.size):
        output = detector.update([residual[k], other[k]])
        assert output.ready == (k >= 2**EXPONENT - 1)
        if output.evaluated:
            decisions.append(output.decision)
            np.testing.assert_array_equal(output.contact, output.probability >= 0.5)
    found = np.array(decisions)
    np.testing.assert_allclose(found[:, 0], _batch_decisions(model, residual), atol=1e-10)
    np.testing.assert_allclose(found[:, 1], _batch_decisions(model, other), atol=1e-10)


def test_stride_repeats_the_last_answer(model: object) -> None:
    residual = synthetic_residual(3.0, seed=2).residual
    detector = ContactDetector(model, exponent=EXPONENT, height=HEIGHT, stride=16)
    evaluated = [detector.update(r).evaluated for r in residual]
    first = 2**EXPONENT - 1
    assert np.flatnonzero(evaluated).tolist() == list(range(first, residual.size, 16))


def test_any_classifier_goes_through_decision_function() -> None:
    episode = synthetic_residual(30.0, seed=4)
    windows = window_residual(episode.residual, episode.tags, EXPONENT, hop=16)
    features = wavelet_packet_features(windows.windows, HEIGHT)
    logistic = LogisticRegression(max_iter=2000).fit(features, windows.labels)
    detector = ContactDetector(logistic, exponent=EXPONENT, height=HEIGHT)
    outputs = [detector.update(r) for r in episode.residual[:200]]
    batch = logistic.decision_function(
        wavelet_packet_features(
            window_residual(episode.residual[:200], np.zeros(200), EXPONENT, hop=1).windows, HEIGHT
        )
    )
    np.testing.assert_allclose([o.decision[0] for o in outputs if o.evaluated], batch, atol=1e-9)


@pytest.mark.parametrize(("slope", "offset"), [(0.5, -1.0), (1.0, 0.0), (3.0, 1.5)])
def test_calibration_recovers_a_logistic_law(slope: float, offset: float) -> None:
    rng = np.random.default_rng(0)
    decision = rng.normal(scale=3.0, size=20000)
    chance = 1.0 / (1.0 + np.exp(-(slope * decision + offset)))
    labels = np.where(rng.uniform(size=decision.size) < chance, 1, -1)
    a, b = calibrate_logistic(decision, labels)
    assert a == pytest.approx(slope, rel=0.1)
    assert b == pytest.approx(offset, abs=0.1)


def test_detector_arguments_are_checked(model: object) -> None:
    with pytest.raises(ContactInputError, match="features"):
        ContactDetector(model, exponent=EXPONENT + 1, height=HEIGHT)
    with pytest.raises(ContactInputError, match="exponent"):
        ContactDetector(model, exponent=16, height=HEIGHT)
    with pytest.raises(ContactInputError, match="stride"):
        ContactDetector(model, exponent=EXPONENT, height=HEIGHT, stride=0)
    detector = ContactDetector(model, exponent=EXPONENT, height=HEIGHT, n_flippers=2)
    with pytest.raises(ContactInputError, match="2 finite values"):
        detector.update([1.0])
    with pytest.raises(ContactInputError, match="2 finite values"):
        detector.update([1.0, np.nan])


def test_decimated_detector_equals_the_pipeline_on_block_mean_windows(model: object) -> None:
    """q = 2: one evaluation per two calls, on the window of block means; same decisions."""
    residual = synthetic_residual(4.0, seed=6).residual
    detector = ContactDetector(model, exponent=EXPONENT, height=HEIGHT, decimation=2)
    outputs = [detector.update(r) for r in residual]
    evaluated = [k for k, o in enumerate(outputs) if o.evaluated]
    span = 2 * 2**EXPONENT
    assert evaluated == list(range(span - 1, residual.size - residual.size % 2, 2))
    decisions = np.array([outputs[k].decision[0] for k in evaluated])
    batch = _batch_decisions(model, block_mean(residual, 2))
    np.testing.assert_allclose(decisions, batch, rtol=0, atol=1e-10)
    predicted = model.predict(  # type: ignore[attr-defined]
        wavelet_packet_features(
            window_residual(
                block_mean(residual, 2), np.zeros(residual.size // 2), EXPONENT, hop=1
            ).windows,
            HEIGHT,
        )
    )
    np.testing.assert_array_equal(decisions > 0, predicted == 1)


def test_block_mean_sums_in_the_online_order() -> None:
    values = np.random.default_rng(1).normal(size=(9, 2))
    np.testing.assert_array_equal(
        block_mean(values, 3), (values[0::3] + values[1::3] + values[2::3]) / 3
    )
    assert block_mean(values, 4).shape == (2, 2)
    with pytest.raises(ContactInputError, match="decimation"):
        block_mean(values, 0)


def test_debounce_needs_confirm_hits_and_release_misses(model: object) -> None:
    """The held decision switches on after 3 raw contacts in a row and off after 2 misses."""
    residual = synthetic_residual(8.0, seed=7).residual
    plain = ContactDetector(model, exponent=EXPONENT, height=HEIGHT)
    debounced = ContactDetector(model, exponent=EXPONENT, height=HEIGHT, confirm=3, release=2)
    raw = np.array([plain.update(r).contact[0] for r in residual])
    held = np.array([debounced.update(r).contact[0] for r in residual])
    expected, state, hits, misses = [], False, 0, 0
    for value in raw:
        hits, misses = (hits + 1, 0) if value else (0, misses + 1)
        state = misses < 2 if state else hits >= 3
        expected.append(state)
    np.testing.assert_array_equal(held, expected)
    assert raw.sum() > held.sum() > 0


def test_extra_signals_are_windowed_and_appended() -> None:
    """A model on [WPD, mean of an extra signal over the span]: online equals batch."""
    episode = synthetic_residual(30.0, seed=8)
    windows = window_residual(episode.residual, episode.tags, EXPONENT, hop=8)
    level = np.cumsum(np.random.default_rng(2).normal(size=episode.residual.size)) * 0.01
    spans = np.lib.stride_tricks.sliding_window_view(level, 2**EXPONENT)
    features = np.hstack(
        [wavelet_packet_features(windows.windows, HEIGHT), spans[windows.starts].mean(1)[:, None]]
    )
    logistic = LogisticRegression(max_iter=3000).fit(features, windows.labels)

    def mean_of_signal(extra: np.ndarray) -> np.ndarray:
        return extra.mean(axis=1)  # (F, S, 1) -> (F, 1)

    detector = ContactDetector(
        logistic, exponent=EXPONENT, height=HEIGHT, n_extra_signals=1, extra_features=mean_of_signal
    )
    outputs = [
        detector.update(r, [[x]]) for r, x in zip(episode.residual[:300], level[:300], strict=True)
    ]
    every = window_residual(episode.residual[:300], np.zeros(300), EXPONENT, hop=1)
    batch = logistic.decision_function(
        np.hstack(
            [
                wavelet_packet_features(every.windows, HEIGHT),
                spans[every.starts].mean(1)[:, None],
            ]
        )
    )
    np.testing.assert_allclose([o.decision[0] for o in outputs if o.evaluated], batch, atol=1e-9)
    with pytest.raises(ContactInputError, match="extra signals"):
        detector.update(0.0)
    with pytest.raises(ContactInputError, match="extra_features"):
        ContactDetector(logistic, exponent=EXPONENT, height=HEIGHT, n_extra_signals=1)
