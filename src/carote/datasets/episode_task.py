"""One dataset episode as a self-contained task: simulate, observe, serialize (runs on a worker).

A task carries everything it needs (the course, the episode's seed and duration, the observer's
settings), so any worker of any cluster can run it; its result is the episode file's bytes, so
workers need no shared file system. The client writes the files (:mod:`carote.datasets.generate`).

Episode seeds come from the dataset seed and the episode index through
:class:`numpy.random.SeedSequence`, so datasets with neighbouring seeds share no episode and an
episode's content does not depend on which worker ran it or in which order.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from carote.datasets.manifest import code_versions
from carote.dynamics import FloatingBaseDynamics, RigidBodyModel
from carote.errors import ConfigurationError
from carote.terrain.course import Course
from carote.vehicles.body_tree import flipper_names
from carote.vehicles.episode import run_episode
from carote.vehicles.episode_file import episode_bytes
from carote.vehicles.flipper_observer import (
    DEFAULT_FLIPPER_OBSERVER_GAIN,
    OBSERVER_READINGS,
    flipper_observer,
)

__all__ = [
    "OBSERVER_MODELS",
    "EpisodeOutcome",
    "EpisodeTask",
    "ObserverSettings",
    "episode_seed",
    "simulate_episode",
]


#: The observer's models: the nominal one, the CAD-error one (:mod:`carote.vehicles.cad_error`), or
#: an identified one read from a file (:mod:`carote.vehicles.identified_vehicle_model`).
OBSERVER_MODELS = ("nominal", "cad_error", "identified")


@dataclass(frozen=True)
class ObserverSettings:
    """The residual generator of a dataset.

    Attributes:
        gain_per_s: Observer gain K [1/s].
        reading: ``"floating_base"`` (measured base twist) or ``"fixed_base"`` (eq. 4.4 ablation).
        model: The model the observer trusts (:data:`OBSERVER_MODELS`).
        model_file: The identified model's file, as given (``"identified"`` only; information:
            resuming compares :attr:`model_sha256`, so another working directory may resume).
        model_text: That file's text, byte for byte (UTF-8): the task carries it, so workers need
            no shared file system.
        model_sha256: SHA-256 of the file's bytes, what ``sha256sum`` prints (``"identified"``
            only; derived from :attr:`model_text` when not given).
    """

    gain_per_s: float = DEFAULT_FLIPPER_OBSERVER_GAIN
    reading: str = "floating_base"
    model: str = "nominal"
    model_file: str = ""
    model_text: str = field(default="", repr=False)
    model_sha256: str = ""

    @classmethod
    def with_model(cls, gain_per_s: float, reading: str, model: str) -> ObserverSettings:
        """Settings for ``--observer-model``: ``nominal``, ``cad_error`` or a model file's path.

        The file is read once, here: its bytes' SHA-256 goes to the manifest and its text to
        the workers, before any episode runs.

        Raises:
            ConfigurationError: ``model`` is neither ``nominal``, ``cad_error`` nor an existing
                file (empty, missing or a folder).
            ModelFileError: The file cannot be read or is not a vehicle model (names the file
                and the key).
        """
        if model in ("nominal", "cad_error"):
            return cls(gain_per_s, reading, model)
        from pathlib import Path

        from carote.identification.errors import ModelFileError
        from carote.vehicles.identified_vehicle_model import IdentifiedVehicleModel

        if not model or not Path(model).is_file():
            why = "no such file" if not model or not Path(model).exists() else "not a file"
            raise ConfigurationError(
                f"--observer-model must be nominal, cad_error or a vehicle_model.json file, "
                f"got {model!r} ({why})"
            )
        try:
            raw = Path(model).read_bytes()
            text = raw.decode("utf-8")
        except OSError as exc:
            raise ModelFileError(model, "", f"cannot read the file ({exc.strerror})") from exc
        except UnicodeDecodeError as exc:
            raise ModelFileError(model, "", f"not UTF-8 text ({exc.reason})") from exc
        IdentifiedVehicleModel.from_json(text, model)  # raises, naming the file and key
        return cls(gain_per_s, reading, "identified", model, text, hashlib.sha256(raw).hexdigest())

    def manifest_entry(self) -> dict[str, Any]:
        """What the manifest records: gain, reading and any model other than the nominal one.

        The model's kind, and for an identified one its file (as given) and the SHA-256 of the
        file's bytes (not its text). A nominal dataset's entry is what it was before models were
        selectable, so its manifest and resumption are unchanged.
        """
        entry: dict[str, Any] = {"gain_per_s": self.gain_per_s, "reading": self.reading}
        if self.model != "nominal":
            entry["model"] = self.model
            if self.model == "identified":
                entry["model_file"] = self.model_file
                entry["model_sha256"] = self.model_sha256
        return entry

    def resumed_entry(self, stored: Any) -> dict[str, Any]:
        """:meth:`manifest_entry` as compared with a manifest's ``stored`` observer entry.

        An identified model is the same model when its bytes' SHA-256 is: the entry then takes
        the stored ``model_file`` (the path is information only), so a dataset resumes from
        another working directory or with the file moved.
        """
        entry = self.manifest_entry()
        if (
            "model_sha256" in entry
            and isinstance(stored, dict)
            and stored.get("model_sha256") == entry["model_sha256"]
            and isinstance(stored.get("model_file"), str)
        ):
            entry["model_file"] = stored["model_file"]
        return entry

    def rigid_body_model(self) -> RigidBodyModel | None:
        """The observer's model: None for the nominal one (the observer builds it).

        Raises:
            ModelFileError: The carried text is not a vehicle model.
        """
        if self.model == "nominal":
            return None
        if self.model == "cad_error":
            from carote.vehicles.cad_error import cad_error_model

            return FloatingBaseDynamics(cad_error_model(), actuated=flipper_names())
        from carote.vehicles.identified_vehicle_model import IdentifiedVehicleModel

        return IdentifiedVehicleModel.from_json(self.model_text, self.model_file).dynamics()

    def __post_init__(self) -> None:
        """Refuse an unknown reading or model or a gain that is not positive (before any task)."""
        if self.model not in OBSERVER_MODELS:
            raise ConfigurationError(
                f"unknown observer model {self.model!r}; choose one of {', '.join(OBSERVER_MODELS)}"
            )
        if (self.model == "identified") != bool(self.model_text):
            raise ConfigurationError(
                "an identified observer model needs the model file's text, and only it"
            )
        if self.model == "identified" and not self.model_sha256:
            object.__setattr__(
                self, "model_sha256", hashlib.sha256(self.model_text.encode()).hexdigest()
            )
        if self.reading not in OBSERVER_READINGS:
            raise ConfigurationError(
                f"unknown observer reading {self.reading!r}; "
                f"choose one of {', '.join(OBSERVER_READINGS)}"
            )
        if not self.gain_per_s > 0.0 or not np.isfinite(self.gain_per_s):
            raise ConfigurationError(f"observer gain must be > 0 [1/s], got {self.gain_per_s}")


@dataclass(frozen=True)
class EpisodeTask:
    """Episode ``index`` of a dataset.

    Attributes:
        index: Episode number, 0-based.
        seed: The episode's own seed (terrain and operator), from :func:`episode_seed`.
        course: The course.
        duration_s: Simulated time [s].
        observer: The residual generator.
        code: The code versions the dataset was started with (:func:`code_versions`); a worker
            whose versions differ refuses the task (its files would not be bit-identical).
            Empty: no check.
    """

    index: int
    seed: int
    course: Course
    duration_s: float
    observer: ObserverSettings = field(default_factory=ObserverSettings)
    code: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class EpisodeOutcome:
    """What a task returns.

    Attributes:
        index: Episode number.
        seed: The episode's seed.
        status: ``"ok"``, ``"diverged"``, ``"flipped"`` or ``"error"`` (an exception in the task).
        reason: Why a faulted episode ended ("" when ``ok``).
        samples: Samples recorded (up to the fault for a faulted episode).
        simulated_s: Simulated time [s] recorded.
        wall_s: Wall-clock time [s] the task took (not part of the manifest: it varies).
        payload: The episode file's bytes; empty unless ``ok`` (faulted episodes get no file).
        sha256: Hex digest of ``payload`` ("" without one).
        plan: The operator's draws (as plain data).
        deepest_penetration_m: Deepest vehicle-terrain penetration [m].
    """

    index: int
    seed: int
    status: str
    reason: str
    samples: int
    simulated_s: float
    wall_s: float
    payload: bytes
    sha256: str
    plan: dict[str, Any]
    deepest_penetration_m: float


def episode_seed(dataset_seed: int, index: int) -> int:
    """Seed of episode ``index`` of the dataset seeded ``dataset_seed`` (both >= 0), in [0, 2^32)."""
    sequence = np.random.SeedSequence(entropy=dataset_seed, spawn_key=(index,))
    return int(sequence.generate_state(1, np.uint32)[0])


def simulate_episode(task: EpisodeTask) -> EpisodeOutcome:
    """Run ``task``: drive the course with the observer running and serialize the record.

    An exception inside the simulation does not escape: the outcome has status ``"error"`` and
    the exception in ``reason``, so the dataset's manifest flags it. (A worker that *dies* is
    handled by the scheduler, which runs the task again elsewhere.)
    """
    start = time.perf_counter()
    here = code_versions()
    differ = [f"{k} {here.get(k)!r} (dataset: {v!r})" for k, v in task.code if here.get(k) != v]
    if differ:
        return EpisodeOutcome(
            task.index, task.seed, "error", f"this worker runs other code: {', '.join(differ)}",
            0, 0.0, 0.0, b"", "", {}, 0.0,
        )  # fmt: skip
    try:
        observer = flipper_observer(
            task.observer.gain_per_s,
            task.observer.reading,  # type: ignore[arg-type]
            model=task.observer.rigid_body_model(),
        )
        record = run_episode(task.course, task.seed, task.duration_s, residual=observer)
    except Exception as exc:  # flagged in the manifest; see the docstring
        return EpisodeOutcome(
            task.index, task.seed, "error", f"{type(exc).__name__}: {exc}", 0, 0.0,
            time.perf_counter() - start, b"", "", {}, 0.0,
        )  # fmt: skip
    payload = episode_bytes(record) if record.status == "ok" else b""
    return EpisodeOutcome(
        index=task.index,
        seed=task.seed,
        status=record.status,
        reason=record.reason,
        samples=record.samples,
        simulated_s=record.samples * record.dt_s,
        wall_s=time.perf_counter() - start,
        payload=payload,
        sha256=hashlib.sha256(payload).hexdigest() if payload else "",
        plan=asdict(record.plan),
        deepest_penetration_m=record.deepest_penetration_m,
    )
