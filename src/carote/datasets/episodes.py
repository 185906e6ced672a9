"""The finished episodes of one or more dataset folders, with the course each was driven on.

A *dataset folder* holds a ``manifest.json`` (:mod:`carote.datasets.manifest`); a *collection* is a
folder whose immediate sub-folders are dataset folders (one per course, say). Consumers such as
the classifier take any mix of both and get one flat, sorted list of :class:`DatasetEpisode`:
the course name (for splits by terrain), the dataset folder and episode index (for splits grouped
by episode) and a :meth:`DatasetEpisode.load` that reads the record only when asked.
Episodes whose manifest status is not ``"ok"`` (diverged, flipped over, failed) are left out.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from carote.datasets.manifest import MANIFEST_NAME, DatasetError, read_manifest
from carote.vehicles.episode import EpisodeRecord
from carote.vehicles.episode_file import load_episode

__all__ = ["DatasetEpisode", "dataset_episodes", "dataset_folders"]


@dataclass(frozen=True)
class DatasetEpisode:
    """One finished episode of a dataset folder.

    Attributes:
        course: Name of the course it was driven on (from the manifest's configuration).
        dataset: The dataset folder.
        index: The episode's index in its dataset.
        seed: The episode's own seed.
        path: The episode file.
    """

    course: str
    dataset: Path
    index: int
    seed: int
    path: Path

    @property
    def group(self) -> str:
        """A key unique to the episode across folders (for splits grouped by episode)."""
        return f"{self.dataset.name}/{self.index}"

    def load(self) -> EpisodeRecord:
        """Read the episode's record.

        Raises:
            InputError: The file is missing or unreadable.
        """
        return load_episode(self.path)


def dataset_folders(paths: Iterable[str | Path]) -> list[Path]:
    """The dataset folders named by ``paths`` (each a dataset folder or a collection of them).

    Raises:
        DatasetError: A path does not exist, or holds neither a manifest nor dataset sub-folders.
    """
    folders: list[Path] = []
    for item in paths:
        path = Path(item)
        if not path.is_dir():
            raise DatasetError(f"{path}: no such dataset folder")
        if (path / MANIFEST_NAME).exists():
            folders.append(path)
            continue
        children = sorted(c for c in path.iterdir() if (c / MANIFEST_NAME).exists())
        if not children:
            raise DatasetError(
                f"{path}: neither a dataset folder (no {MANIFEST_NAME}) nor a collection of them "
                "(no sub-folder has one); make one with `carote contact dataset`"
            )
        folders.extend(children)
    return folders


def dataset_episodes(paths: Iterable[str | Path]) -> list[DatasetEpisode]:
    """The finished (status ``"ok"``) episodes of the dataset folders named by ``paths``.

    Returns:
        Episodes sorted by (course, dataset folder, index).

    Raises:
        DatasetError: A folder is not a dataset (see :func:`dataset_folders`) or its manifest names
            a file that is missing.
    """
    episodes: list[DatasetEpisode] = []
    for folder in dataset_folders(paths):
        manifest = read_manifest(folder)
        if manifest is None:  # pragma: no cover - dataset_folders checked the file exists
            raise DatasetError(f"{folder}: no {MANIFEST_NAME}")
        course = str(manifest.get("config", {}).get("course", {}).get("name", folder.name))
        for entry in manifest.get("episodes", []):
            if entry.get("status") != "ok" or not entry.get("file"):
                continue
            path = folder / str(entry["file"])
            if not path.exists():
                raise DatasetError(
                    f"{folder / MANIFEST_NAME}: episode {entry.get('index')} names {path.name}, "
                    "which is missing (re-run the dataset command to resume and rewrite it)"
                )
            episodes.append(
                DatasetEpisode(course, folder, int(entry["index"]), int(entry["seed"]), path)
            )
    return sorted(episodes, key=lambda e: (e.course, str(e.dataset), e.index))
