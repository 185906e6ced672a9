"""Chapter 4: batched wavelet packets against pywt.WaveletPacket; the online contact detector.

The online cases time ``ContactDetector.update`` with the synthetic test model and with the
shipped model (``carote.contact.load_model()``), whose cost grows with its support vectors.
``benchmarks/run.py`` picks up ``CASES`` (each call decomposes the same 256 windows, so the ratio is
also the per-window ratio). Run this file directly for per-window medians over several (N, h):
``PYTHONPATH=src python benchmarks/bench_contact.py [--repeats R]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from carote.contact import (
    ContactDetector,
    fgm_rbf_svm,
    load_model,
    synthetic_residual,
    wavelet_packet_features,
    wavelet_packet_features_reference,
    window_residual,
)
from harness import Case

WINDOWS = 256
_rng = np.random.default_rng(0)
_batch = {n: _rng.normal(size=(WINDOWS, 2**n)) for n in (5, 6, 7, 8, 9)}

# Online detector (issue 12, section 5): N = 6, h = 3, FGM + RBF SVM trained on a synthetic episode.
_episode = synthetic_residual(60.0, seed=0)
_training = window_residual(_episode.residual, _episode.tags, 6, hop=16)
_model = fgm_rbf_svm(8, 0.1, gamma=1.0 / 30.0).fit(
    wavelet_packet_features(_training.windows, 3), _training.labels
)
_stream = synthetic_residual(20.0, seed=1).residual


def _detector_case(flippers: int, stride: int) -> object:
    detector = ContactDetector(_model, exponent=6, height=3, n_flippers=flippers, stride=stride)
    samples = np.repeat(_stream[:, None], flippers, axis=1)
    state = {"k": 0}

    def call() -> object:
        k = state["k"] = (state["k"] + 1) % len(samples)
        return detector.update(samples[k])

    for _ in range(100):  # fill the window: every timed call evaluates (stride 1)
        call()
    return call


# The shipped model (N = 6, h = 3, q = 2, FGM + RBF SVM, debounced): per call as deployed
# (an evaluation every q = 2 calls), and its scorer evaluated on every call (q = 1).
_shipped = load_model()
_shipped_settings = _shipped.features


def _shipped_case(decimation: int) -> object:
    if decimation == _shipped_settings.decimation:
        detector = _shipped.detector(4)
    else:
        detector = ContactDetector(
            _shipped.scorer,
            exponent=_shipped_settings.exponent,
            height=_shipped_settings.height,
            n_flippers=4,
            decimation=decimation,
            calibration=_shipped.calibration,
            threshold=_shipped.threshold,
            confirm=_shipped.confirm,
            release=_shipped.release,
        )
    samples = np.repeat(_stream[:, None], 4, axis=1)
    state = {"k": 0}

    def call() -> object:
        k = state["k"] = (state["k"] + 1) % len(samples)
        return detector.update(samples[k])

    for _ in range(400):  # fill the window
        call()
    return call


def _pipeline_per_window() -> object:
    window = _stream[None, :64]
    return _model.decision_function(wavelet_packet_features(window, 3))


CASES = [
    Case(
        f"contact: WPD batched cascade, N=8 h=5, {WINDOWS} windows",
        lambda: wavelet_packet_features(_batch[8], 5),
        peer=f"contact: pywt.WaveletPacket, N=8 h=5, {WINDOWS} windows",
    ),
    Case(
        f"contact: pywt.WaveletPacket, N=8 h=5, {WINDOWS} windows",
        lambda: wavelet_packet_features_reference(_batch[8], 5),
    ),
    Case(
        "contact: ContactDetector.update, 1 flipper, N=6 h=3, every call",
        _detector_case(1, 1),  # type: ignore[arg-type]
        peer="contact: WPD + Pipeline.decision_function, one window",
        target_us=50.0,
    ),
    Case(
        "contact: ContactDetector.update, 4 flippers, N=6 h=3, every call",
        _detector_case(4, 1),  # type: ignore[arg-type]
        target_us=50.0,
    ),
    Case("contact: WPD + Pipeline.decision_function, one window", _pipeline_per_window),
    Case(
        "contact: ContactDetector.update, shipped model, 4 flippers, as deployed (q=2)",
        _shipped_case(2),  # type: ignore[arg-type]
        target_us=50.0,
    ),
    Case(
        "contact: ContactDetector.update, shipped model, 4 flippers, every call (q=1)",
        _shipped_case(1),  # type: ignore[arg-type]
        target_us=50.0,
    ),
]


def _per_window_us(function: object, repeats: int) -> list[float]:
    timer = timeit.Timer(function)  # type: ignore[arg-type]
    number, _ = timer.autorange()
    return [t / number / WINDOWS * 1e6 for t in timer.repeat(repeat=repeats, number=number)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(f"per-window medians over {args.repeats} repeats, {WINDOWS} windows per call")
    print(f"{'N':>2} {'h':>2} {'batched us':>11} {'WaveletPacket us':>17} {'ratio':>7}  max |diff|")
    for exponent, height in ((5, 3), (6, 4), (7, 5), (8, 5), (8, 7), (9, 5), (9, 9)):
        windows = _batch[exponent]
        batched = statistics.median(
            _per_window_us(lambda w=windows, h=height: wavelet_packet_features(w, h), args.repeats)
        )
        reference = statistics.median(
            _per_window_us(
                lambda w=windows, h=height: wavelet_packet_features_reference(w, h), args.repeats
            )
        )
        difference = np.abs(
            wavelet_packet_features(windows, height)
            - wavelet_packet_features_reference(windows, height)
        ).max()
        print(
            f"{exponent:>2} {height:>2} {batched:>11.2f} {reference:>17.2f} "
            f"{reference / batched:>6.1f}x  {difference:.1e}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
