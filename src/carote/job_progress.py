"""The progress bar of CAROTE's long jobs (datasets, sweeps): one rich bar on stderr.

The bar counts finished units of work (resumed ones already counted as completed) and shows a
short status text beside the count, e.g. ``3 faulted`` or the last finished cell.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["job_progress"]


@contextmanager
def job_progress(
    description: str, total: int, completed: int, show: bool, status: str = ""
) -> Iterator[Callable[[str], None]]:
    """A progress bar over ``total`` units; ``advance(status)`` counts one and sets the status.

    Args:
        description: What the bar counts, shown first.
        total: Units of work in all.
        completed: Units already done when the bar starts (a resumed job).
        show: Draw the bar (False: nothing is printed).
        status: The status text until the first unit finishes.
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        disable=not show,
    )
    with bar:
        task = bar.add_task(description, total=total, completed=completed, status=status)

        def advance(new_status: str) -> None:
            bar.update(task, advance=1, status=new_status)

        yield advance
