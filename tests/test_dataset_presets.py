"""Dataset presets: resolution, validation, and a collection that dataset_episodes reads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from carote.cli import main
from carote.datasets import dataset_episodes, read_manifest
from carote.datasets.presets import (
    COLLECTION_NAME,
    DATASET_PRESETS,
    DEFAULT_EPISODES_PER_COURSE,
    SHIPPED_COURSES,
    DatasetPreset,
    PresetCourse,
    dataset_preset,
    generate_collection,
)
from carote.errors import ConfigurationError, ScenarioError
from carote.terrain.course import load_course, shipped_course_names
from tests.cli_bad_input import BadInput, check_refused


def test_the_default_preset_drives_every_shipped_course_for_its_whole_duration() -> None:
    preset = dataset_preset("default")
    assert shipped_course_names() == SHIPPED_COURSES
    assert [entry.course for entry in preset.courses] == list(shipped_course_names())
    assert all(entry.episodes == DEFAULT_EPISODES_PER_COURSE for entry in preset.courses)
    assert all(entry.duration_s is None for entry in preset.courses)  # the course's own
    assert preset.episodes == 5 * DEFAULT_EPISODES_PER_COURSE
    expected = sum(load_course(name).drive.duration_s for name in shipped_course_names())
    assert preset.simulated_s() == pytest.approx(DEFAULT_EPISODES_PER_COURSE * expected)
    assert preset.simulated_s() == pytest.approx(1040.0)  # what docs/datasets.md measured


def test_an_unknown_preset_names_the_valid_ones() -> None:
    with pytest.raises(ConfigurationError, match=r"--preset 'big' .* valid: default, smoke"):
        dataset_preset("big")
    assert set(DATASET_PRESETS) == {"default", "smoke"}


def test_a_bad_seed_or_course_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    with pytest.raises(ConfigurationError, match="--seed must be an integer >= 0"):
        generate_collection(dataset_preset("smoke"), tmp_path / "a", seed=-1, workers=0)
    moon = DatasetPreset("moon", "", (PresetCourse("flat", 1, 0.1), PresetCourse("moon", 1)))
    with pytest.raises(ScenarioError, match="moon"):
        generate_collection(moon, tmp_path / "b", workers=0)
    twice = DatasetPreset("twice", "", (PresetCourse("flat", 1, 0.1),) * 2)
    with pytest.raises(ConfigurationError, match="names a course twice"):
        generate_collection(twice, tmp_path / "c", workers=0)
    assert not any((tmp_path / name).exists() for name in "abc")


def test_a_collection_is_one_dataset_folder_per_course(tmp_path: Path) -> None:
    tiny = DatasetPreset(
        "tiny", "two short courses", (PresetCourse("step", 2, 0.05), PresetCourse("flat", 1, 0.05))
    )
    summaries = generate_collection(tiny, tmp_path, seed=3, workers=0, progress=False)
    assert [s.counts for s in summaries] == [{"ok": 2}, {"ok": 1}]
    for k, name in enumerate(("step", "flat")):
        manifest = read_manifest(tmp_path / name)
        assert manifest is not None
        assert manifest["config"]["seed"] == 3 + k  # course k: seed + k
        assert manifest["config"]["course"]["name"] == name
    episodes = dataset_episodes([tmp_path])
    assert [(e.course, e.index) for e in episodes] == [("flat", 0), ("step", 0), ("step", 1)]
    description = json.loads((tmp_path / COLLECTION_NAME).read_text(encoding="utf-8"))
    assert description["preset"] == "tiny"
    assert [c["seed"] for c in description["courses"]] == [3, 4]
    again = generate_collection(tiny, tmp_path, seed=3, workers=0, progress=False)
    assert [s.skipped for s in again] == [2, 1]  # resumed: nothing to run


PRESET_CASES = [
    BadInput("preset-and-course", ("contact", "dataset", "--preset", "default", "--course",
             "flat", "--out", "{tmp}/out"), "drop --course"),
    BadInput("preset-and-episodes", ("contact", "dataset", "--preset", "smoke", "--episodes",
             "3", "--duration", "1", "--out", "{tmp}/out"), "drop --episodes, --duration"),
    BadInput("unknown-preset", ("contact", "dataset", "--preset", "huge", "--out", "{tmp}/out"),
             "not a dataset preset; valid: default, smoke"),
    BadInput("no-course", ("contact", "dataset", "--episodes", "2", "--out", "{tmp}/out"),
             "give --course (or --preset NAME"),
    BadInput("nothing", ("contact", "dataset", "--out", "{tmp}/out"),
             "give --course and --episodes (or --preset NAME"),
]  # fmt: skip


@pytest.mark.parametrize("case", PRESET_CASES, ids=[case.id for case in PRESET_CASES])
def test_bad_preset_input_is_one_line_and_writes_nothing(
    case: BadInput, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    check_refused(case, tmp_path, capsys)
    assert not (tmp_path / "out").exists()


def test_the_smoke_preset_from_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "smoke"
    argv = ["contact", "dataset", "--preset", "smoke", "--out", str(out), "--workers", "0",
            "--quiet", "--json"]  # fmt: skip
    assert main(argv) == 0
    summaries = json.loads(capsys.readouterr().out)
    assert [Path(s["folder"]).name for s in summaries] == list(shipped_course_names())
    assert all(s["counts"] == {"ok": 1} and s["simulated_s"] == 1.0 for s in summaries)
    assert {e.course for e in dataset_episodes([out])} == set(shipped_course_names())
