"""dataset_episodes: dataset folders and collections of them, finished episodes only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from carote.datasets import DatasetError, dataset_episodes, dataset_folders
from carote.datasets.manifest import MANIFEST_FORMAT_VERSION, MANIFEST_NAME


def _dataset(folder: Path, course: str, statuses: list[str]) -> None:
    folder.mkdir(parents=True)
    entries = []
    for index, status in enumerate(statuses):
        name = f"episode_{index:05d}.parquet" if status == "ok" else None
        if name:
            (folder / name).write_bytes(b"")
        entries.append({"index": index, "seed": 100 + index, "file": name, "status": status})
    manifest = {
        "format_version": MANIFEST_FORMAT_VERSION,
        "config": {"course": {"name": course, "table": {}}},
        "episodes": entries,
    }
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest), encoding="utf-8")


def test_collection_and_single_folder_give_sorted_ok_episodes(tmp_path: Path) -> None:
    _dataset(tmp_path / "all" / "stairs", "stairs", ["ok", "flipped", "ok"])
    _dataset(tmp_path / "all" / "flat", "flat", ["ok"])
    _dataset(tmp_path / "extra", "rubble", ["diverged", "ok"])
    episodes = dataset_episodes([tmp_path / "all", tmp_path / "extra"])
    assert [(e.course, e.index, e.seed) for e in episodes] == [
        ("flat", 0, 100),
        ("rubble", 1, 101),
        ("stairs", 0, 100),
        ("stairs", 2, 102),
    ]
    assert len({e.group for e in episodes}) == 4
    assert dataset_folders([tmp_path / "extra"]) == [tmp_path / "extra"]


def test_missing_folder_empty_collection_and_missing_file_are_named(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no such dataset folder"):
        dataset_episodes([tmp_path / "nowhere"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="neither a dataset folder"):
        dataset_episodes([tmp_path / "empty"])
    _dataset(tmp_path / "broken", "flat", ["ok"])
    (tmp_path / "broken" / "episode_00000.parquet").unlink()
    with pytest.raises(DatasetError, match=r"episode_00000\.parquet, which is missing"):
        dataset_episodes([tmp_path / "broken"])
