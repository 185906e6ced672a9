"""Labelled residual datasets of the tracked vehicle, generated on Dask (thesis ch. 4, issue 11).

:func:`generate_dataset` runs one episode per Dask task (a ``LocalCluster`` by default, or an
existing scheduler), writes one Parquet file per episode and a ``manifest.json`` atomically, and
resumes an interrupted run. Dask is imported only when a dataset is generated (extra
``dataset``).
"""

from carote.datasets.episode_task import (
    EpisodeOutcome,
    EpisodeTask,
    ObserverSettings,
    episode_seed,
    simulate_episode,
)
from carote.datasets.episodes import DatasetEpisode, dataset_episodes, dataset_folders
from carote.datasets.generate import DatasetSummary, generate_dataset
from carote.datasets.manifest import (
    MANIFEST_FORMAT_VERSION,
    MANIFEST_NAME,
    DatasetConfig,
    DatasetError,
    course_of_manifest,
    dataset_config,
    episode_file_name,
    read_manifest,
)

__all__ = [
    "MANIFEST_FORMAT_VERSION",
    "MANIFEST_NAME",
    "DatasetConfig",
    "DatasetEpisode",
    "DatasetError",
    "DatasetSummary",
    "EpisodeOutcome",
    "EpisodeTask",
    "ObserverSettings",
    "course_of_manifest",
    "dataset_config",
    "dataset_episodes",
    "dataset_folders",
    "episode_file_name",
    "episode_seed",
    "generate_dataset",
    "read_manifest",
    "simulate_episode",
]
