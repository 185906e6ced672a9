"""``carote contact dataset | show``: a run end to end, the figures, and bad input (one line, exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from carote.cli import main
from carote.datasets.episode_figure import contact_intervals
from carote.errors import RenderingError
from tests.cli_bad_input import BadInput, check_refused

BAD_COURSE = '[[segment]]\ntype = "flat"\nlenght_m = 1.0\n'
CASES = [
    BadInput("unknown-course", ("contact", "dataset", "--course", "moon", "--episodes", "1",
             "--out", "{tmp}/out"), "is neither a readable file nor a shipped course"),
    BadInput("bad-course-key", ("contact", "dataset", "--course", "{tmp}/bad.toml",
             "--episodes", "1", "--out", "{tmp}/out"), "key 'lenght_m'",
             files={"bad.toml": BAD_COURSE}),
    BadInput("zero-episodes", ("contact", "dataset", "--course", "flat", "--episodes", "0",
             "--out", "{tmp}/out"), "--episodes must be an integer >= 1, got 0"),
    BadInput("episodes-not-int", ("contact", "dataset", "--course", "flat", "--episodes", "2.5",
             "--out", "{tmp}/out"), "argument --episodes: invalid int value: '2.5'"),
    BadInput("negative-workers", ("contact", "dataset", "--course", "flat", "--episodes", "1",
             "--workers", "-1", "--out", "{tmp}/out"), "--workers must be an integer >= 0"),
    BadInput("zero-duration", ("contact", "dataset", "--course", "flat", "--episodes", "1",
             "--duration", "0", "--out", "{tmp}/out"), "--duration must be > 0"),
    BadInput("negative-gain", ("contact", "dataset", "--course", "flat", "--episodes", "1",
             "--gain", "-5", "--out", "{tmp}/out"), "observer gain must be > 0"),
    BadInput("unknown-observer", ("contact", "dataset", "--course", "flat", "--episodes", "1",
             "--observer", "wobbly", "--out", "{tmp}/out"), "invalid choice: 'wobbly'"),
    BadInput("missing-episode", ("contact", "show", "{tmp}/nope.parquet", "--out", "{tmp}/out"),
             "not a readable episode file"),
    BadInput("not-an-episode", ("contact", "show", "{tmp}/x.parquet", "--out", "{tmp}/out"),
             "not a readable episode file", files={"x.parquet": "plain text"}),
    BadInput("no-subcommand", ("contact",), "the following arguments are required: COMMAND"),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[case.id for case in CASES])
def test_bad_input_is_one_line_and_writes_nothing(
    case: BadInput, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    check_refused(case, tmp_path, capsys)
    assert not (tmp_path / "out").exists()


def test_a_dataset_run_and_its_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import matplotlib.image

    out = tmp_path / "data"
    argv = ["contact", "dataset", "--course", "step", "--episodes", "1", "--seed", "4",
            "--out", str(out), "--workers", "0", "--duration", "0.4", "--quiet", "--json"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["ran"], summary["counts"], summary["engine"]) == (1, {"ok": 1}, "serial")
    assert main(argv) == 0  # a second run finds the episode finished
    assert json.loads(capsys.readouterr().out)["skipped"] == 1
    try:
        code = main(["contact", "show", str(out / "episode_00000.parquet"), "--out",
                     str(tmp_path / "fig"), "--frames", "3"])  # fmt: skip
    except RenderingError:  # pragma: no cover - only where no OpenGL platform exists
        pytest.skip("no offscreen OpenGL here")
    printed = capsys.readouterr()
    if code == 2 and "offscreen rendering failed" in printed.err:  # pragma: no cover
        pytest.skip("no offscreen OpenGL here")
    assert code == 0
    residuals = matplotlib.image.imread(tmp_path / "fig" / "episode_00000_residuals.png")
    strip = matplotlib.image.imread(tmp_path / "fig" / "episode_00000_strip.png")
    assert residuals.shape[0] > 300
    assert strip.shape[1] > 2.0 * strip.shape[0]  # three frames side by side
    assert np.std(strip[..., :3]) > 0.05  # an image, not a blank canvas


@given(st.lists(st.booleans(), min_size=1, max_size=50))
def test_contact_intervals_cover_exactly_the_true_samples(labels: list[bool]) -> None:
    time_s = np.arange(len(labels)) * 0.001
    intervals = contact_intervals(labels, time_s, 0.001)
    covered = np.zeros(len(labels), dtype=bool)
    for start, end in intervals:
        assert end > start
        covered |= (time_s >= start - 1e-12) & (time_s < end - 1e-12)
    np.testing.assert_array_equal(covered, labels)
    assert len(intervals) == int(
        np.sum(np.diff(np.concatenate(([0], np.asarray(labels, int)))) == 1)
    )
