"""Labelled residual datasets of the tracked vehicle, generated on Dask (thesis ch. 4, issue 11).

:func:`generate_dataset` runs one episode per Dask task (a ``LocalCluster`` by default, or an
existing scheduler), writes one Parquet file per episode and a ``manifest.json`` atomically, and
resumes an interrupted run. :func:`generate_collection` builds a named preset
(:data:`DATASET_PRESETS`; ``default`` is the classifier's training data) as one dataset folder per
course. Dask and pyarrow are imported only when a dataset is generated or read (extra
``dataset``); ``docs/datasets.md`` describes the layout and the presets.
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
from carote.datasets.presets import (
    DATASET_PRESETS,
    DatasetPreset,
    PresetCourse,
    dataset_preset,
    generate_collection,
)

__all__ = [
    "DATASET_PRESETS",
    "MANIFEST_FORMAT_VERSION",
    "MANIFEST_NAME",
    "DatasetConfig",
    "DatasetEpisode",
    "DatasetError",
    "DatasetPreset",
    "DatasetSummary",
    "EpisodeOutcome",
    "EpisodeTask",
    "ObserverSettings",
    "PresetCourse",
    "course_of_manifest",
    "dataset_config",
    "dataset_episodes",
    "dataset_folders",
    "dataset_preset",
    "episode_file_name",
    "episode_seed",
    "generate_collection",
    "generate_dataset",
    "read_manifest",
    "simulate_episode",
]
