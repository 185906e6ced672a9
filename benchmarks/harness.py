"""The :class:`Case` record shared by the benchmark modules."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    """One benchmark case.

    Attributes:
        name: Row label.
        function: Zero-argument callable timed per call.
        peer: Name of a case in the same run to compare against (ratio = peer / this).
        target_us: Target median per call [us], if the issue sets one.
        note: Callable returning a line printed under the table (e.g. a residual or a rate).
    """

    name: str
    function: Callable[[], object]
    peer: str | None = None
    target_us: float | None = None
    note: Callable[[], str] | None = None
