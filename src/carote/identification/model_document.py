"""Reading identified-model files: checked keys and arrays, and the base-parameter split.

The arm's model file (:class:`carote.identification.IdentifiedModel`) and the vehicle's
(:class:`carote.vehicles.identified_vehicle_model.IdentifiedVehicleModel`) store the same
base-parameter split (thesis section 2.2.3: ``beta = B pi`` with ``B = [I K]`` after a pivoted
QR of the regressor) under the same keys; :func:`base_parameters_document` writes it and
:func:`read_base_parameters` reads it back with every check, through a :class:`DocumentReader`
whose errors name the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from carote.identification.base_parameters import BaseParameters
from carote.identification.errors import ModelFileError

__all__ = ["DocumentReader", "base_parameters_document", "read_base_parameters"]


class DocumentReader:
    """Typed access to one parsed JSON model file; every refusal is a :class:`ModelFileError`.

    Attributes:
        document: The parsed top-level object.
        where: The file's name, for the messages.
    """

    def __init__(self, document: Any, where: str) -> None:
        """Wrap ``document``.

        Raises:
            ModelFileError: ``document`` is not a JSON object.
        """
        if not isinstance(document, dict):
            raise ModelFileError(where, "", "the top level must be a JSON object")
        self.document: dict[str, Any] = document
        self.where = where

    def error(self, key: str, message: str) -> ModelFileError:
        """The error for ``key`` of this file."""
        return ModelFileError(self.where, key, message)

    def get(self, key: str, kind: type | tuple[type, ...] | None = None) -> Any:
        """The value of ``key``, of type ``kind`` if given (a boolean is not a number)."""
        if key not in self.document:
            raise self.error(key, "missing")
        value = self.document[key]
        if kind is not None and (
            not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool)
        ):
            names = (
                kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            )
            raise self.error(key, f"must be a {names}, got {type(value).__name__}")
        return value

    def array(
        self, key: str, shape: tuple[int, ...], index_bound: int | None = None
    ) -> npt.NDArray[Any]:
        """A finite array of ``shape`` under ``key``.

        Args:
            key: The key.
            shape: Its shape.
            index_bound: If given, the entries are indices: whole numbers (no booleans, no
                fractions: 1.7 is refused, not truncated) in ``0..index_bound - 1``, returned as
                ``intp``.
        """
        raw = self.get(key, list)
        try:
            value = np.array(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise self.error(key, f"must be an array of numbers ({exc})") from exc
        empty_ok = value.size == 0 and math.prod(shape) == 0
        if (value.shape != shape and not empty_ok) or not np.all(np.isfinite(value)):
            raise self.error(key, f"must be a finite array of shape {shape}, got {value.shape}")
        value = value.reshape(shape)
        if index_bound is None:
            return value
        fractional = np.flatnonzero(value != np.round(value))
        if fractional.size or any(isinstance(x, bool) for x in np.ravel(np.array(raw, object))):
            shown = value.ravel()[fractional[0]] if fractional.size else "a boolean"
            raise self.error(key, f"indices must be whole numbers, got {shown}")
        if value.size and (value.min() < 0 or value.max() >= index_bound):
            raise self.error(key, f"indices must lie in 0..{index_bound - 1}")
        return value.astype(np.intp)


def base_parameters_document(base: BaseParameters) -> dict[str, Any]:
    """The keys of the base-parameter split in a model file (what :func:`read_base_parameters` reads)."""
    return {
        "standard_names": list(base.standard_names),
        "independent": base.independent.tolist(),
        "dependent": base.dependent.tolist(),
        "dependency": base.dependency.tolist(),
        "base_names": list(base.names),
        "tolerance": base.tolerance,
        "rank_margin": None if math.isinf(base.rank_margin) else base.rank_margin,
    }


def read_base_parameters(reader: DocumentReader, standard_names: Sequence[str]) -> BaseParameters:
    """Read the split written by :func:`base_parameters_document`, for these standard parameters.

    Checks: ``standard_names`` are the regressor's columns; ``independent`` and ``dependent``
    are whole-number indices that together list each column exactly once; ``dependency`` is
    ``(r, p - r)``; ``base_names`` are ``r`` strings; ``tolerance`` lies in (0, 1); a missing or
    null ``rank_margin`` reads as infinite.

    Raises:
        ModelFileError: A key missing or failing its check (the message names it).
    """
    names = tuple(standard_names)
    if reader.get("standard_names", list) != list(names):
        raise reader.error("standard_names", "the parameters do not match this model's regressor")
    p = len(names)
    base_names = reader.get("base_names", list)
    if not all(isinstance(n, str) for n in base_names):
        raise reader.error("base_names", "must be a list of names")
    r = len(base_names)
    independent = reader.array("independent", (r,), index_bound=p)
    dependent = reader.array("dependent", (p - r,), index_bound=p)
    counts = np.bincount(np.concatenate([independent, dependent]), minlength=p)
    if np.any(counts != 1):
        column = int(np.flatnonzero(counts != 1)[0])
        raise reader.error(
            "independent",
            f"with 'dependent' must list each of the {p} columns exactly once; column "
            f"{column} ({names[column]}) appears {int(counts[column])} times",
        )
    dependency = reader.array("dependency", (r, p - r))
    tolerance = float(reader.get("tolerance", (int, float)))
    if not 0.0 < tolerance < 1.0:
        raise reader.error("tolerance", f"must be a number in (0, 1), got {tolerance!r}")
    margin = reader.document.get("rank_margin")
    if margin is not None and (isinstance(margin, bool) or not isinstance(margin, int | float)):
        raise reader.error("rank_margin", f"must be a number or null, got {margin!r}")
    return BaseParameters(
        names,
        independent,
        dependent,
        dependency,
        tuple(base_names),
        tolerance,
        math.inf if margin is None else float(margin),
    )
