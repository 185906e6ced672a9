"""Episode records as Parquet files (pyarrow), written atomically (a crash never leaves a partial file).

Layout (format version 2): one table row per physics step, one scalar column per component of each
per-sample array of :class:`~carote.vehicles.episode.EpisodeRecord`, named
``<field>.<component>``: ``flipper_angle_rad.flipper_front_left``, ``track_speed_mps.left``,
``base_quaternion_wxyz.w``, ``contact_force_n.flipper_rear_right.z``, and ``time_s`` alone. Flags
(``contact``, ``contact_raw``) are boolean columns, the rest float64. The record's scalar fields
and the operator's plan go into one JSON string under the schema metadata key
``carote.episode``, with the physics rate and the format version. Any Parquet reader (pandas,
polars, DuckDB, Spark) opens the files; :func:`load_episode` rebuilds the record.

Why Parquet (the issue's preference) and these writer settings, measured on a 30 s episode of
the mixed course (30 000 samples, 66 columns, under a load of 11 on two cores): 9.3 MB with zstd
against 14.2 MB for the uncompressed ``.npz`` of format 1 (deflate gets the ``.npz`` to 9.0 MB
but takes 3.8 s to write, against 0.17 s here); reading takes 0.29 s. Both are small beside
the episode's simulation (6 s at best, 30 s under that load). The bytes are a function of the
record and the pyarrow version only (no timestamps; one row group; dictionary encoding off, so
no size-dependent fallback): an episode re-serialized in another process gives the file a Dask
worker wrote, byte for byte, which the datasets' bit-identity across worker counts relies on;
the dataset manifest records pyarrow's version with the other code versions.

Format-1 files (``.npz``) are still read.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import MISSING, asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from carote.atomic_files import write_atomic
from carote.errors import InputError
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.episode import EpisodeRecord
from carote.vehicles.operator import DrivePlan

__all__ = [
    "EPISODE_FILE_SUFFIX",
    "EPISODE_FORMAT_VERSION",
    "episode_bytes",
    "load_episode",
    "save_episode",
]

#: Version of the file layout (1: ``.npz``, still read; 2: Parquet).
EPISODE_FORMAT_VERSION = 2
#: File name suffix of an episode file.
EPISODE_FILE_SUFFIX = ".parquet"
#: Schema metadata key of the record's scalar fields (JSON).
METADATA_KEY = b"carote.episode"
#: Compression of the Parquet columns (see the module docstring).
COMPRESSION = "zstd"

_XYZ = ("x", "y", "z")
_TRACKS = ("left", "right")


def _array_fields() -> list[str]:
    """The per-sample arrays: the record's fields without a default (the rest describe it)."""
    return [
        f.name
        for f in fields(EpisodeRecord)
        if f.default is MISSING and f.default_factory is MISSING
    ]


def _component_labels(name: str) -> tuple[tuple[str, ...], ...]:
    """The labels of each axis after the sample axis of the array field ``name``."""
    flippers = flipper_names()
    if name == "time_s":
        return ()
    if name.startswith("track_"):
        return (_TRACKS,)
    if name == "base_quaternion_wxyz":
        return (("w", "x", "y", "z"),)
    if name.startswith("base_"):
        return (_XYZ,)
    if name == "contact_force_n":
        return (flippers, _XYZ)
    return (flippers,)


def _columns(name: str) -> list[str]:
    """Column names of the array field ``name``, in C order of its components."""
    columns = [name]
    for labels in _component_labels(name):
        columns = [f"{prefix}.{label}" for prefix in columns for label in labels]
    return columns


def episode_bytes(record: EpisodeRecord) -> bytes:
    """The Parquet bytes of ``record`` (the same record always gives the same bytes)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    metadata: dict[str, Any] = {
        f.name: getattr(record, f.name)
        for f in fields(EpisodeRecord)
        if f.name not in _array_fields()
    }
    metadata["plan"] = asdict(record.plan)
    metadata["sampling_rate_hz"] = 1.0 / record.dt_s if record.dt_s else 0.0
    metadata["format_version"] = EPISODE_FORMAT_VERSION
    names: list[str] = []
    arrays: list[Any] = []
    for name in _array_fields():
        values = np.asarray(getattr(record, name))
        flat = values.reshape(values.shape[0], -1)
        for column, component in zip(_columns(name), flat.T, strict=True):
            names.append(column)
            arrays.append(pa.array(np.ascontiguousarray(component)))
    table = pa.table(arrays, names=names).replace_schema_metadata(
        {METADATA_KEY: json.dumps(metadata, sort_keys=True).encode()}
    )
    sink = pa.BufferOutputStream()
    pq.write_table(
        table,
        sink,
        compression=COMPRESSION,
        use_dictionary=False,
        row_group_size=max(1, table.num_rows),
    )
    return bytes(sink.getvalue().to_pybytes())


def save_episode(path: str | Path, record: EpisodeRecord) -> Path:
    """Write ``record`` to ``path`` (Parquet) through a temporary file and a rename.

    Returns:
        The path written.
    """
    target = Path(path)
    write_atomic(target, episode_bytes(record))
    return target


def _read_parquet(source: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(source)
        metadata = json.loads((table.schema.metadata or {})[METADATA_KEY])
    except (OSError, KeyError, ValueError, pa.ArrowException) as exc:
        raise InputError(f"{source}: not a readable episode file ({exc})") from exc
    arrays: dict[str, Any] = {}
    n = table.num_rows
    for name in _array_fields():
        shape = tuple(len(labels) for labels in _component_labels(name))
        try:
            columns = [table.column(c).to_numpy() for c in _columns(name)]
        except KeyError as exc:
            raise InputError(f"{source}: episode file lacks column {exc}") from exc
        arrays[name] = np.stack(columns, axis=-1).reshape(n, *shape) if shape else columns[0]
    return metadata, arrays


def _read_npz(source: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    try:
        # our own handle: np.load leaves its own open when the archive is broken
        with source.open("rb") as handle, np.load(handle, allow_pickle=False) as archive:
            metadata = json.loads(str(archive["metadata"]))
            arrays = {name: archive[name] for name in _array_fields()}
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"{source}: not a readable episode file ({exc})") from exc
    return metadata, arrays


def load_episode(path: str | Path) -> EpisodeRecord:
    """Read an episode written by :func:`save_episode` (or a format-1 ``.npz``).

    Raises:
        InputError: The file is missing, not an episode file, or of an unknown format version.
    """
    source = Path(path)
    if not source.is_file():
        raise InputError(f"{source}: not a readable episode file (no such file)")
    with source.open("rb") as handle:
        magic = handle.read(4)
    # a format-1 .npz is a zip archive ("PK\x03\x04"); anything else is tried as Parquet
    metadata, arrays = _read_npz(source) if magic == b"PK\x03\x04" else _read_parquet(source)
    version = metadata.pop("format_version", None)
    if version not in (1, EPISODE_FORMAT_VERSION):
        raise InputError(
            f"{source}: episode format {version!r}, expected 1 or {EPISODE_FORMAT_VERSION}"
        )
    metadata.pop("sampling_rate_hz")
    plan = metadata.pop("plan")
    metadata["plan"] = DrivePlan(
        int(plan["seed"]),
        tuple(plan["change_times_s"]),
        tuple(plan["speeds_mps"]),
        tuple(plan["turn_rates_radps"]),
    )
    metadata["flipper_names"] = tuple(metadata["flipper_names"])
    return EpisodeRecord(**arrays, **metadata)
