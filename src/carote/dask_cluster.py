"""The Dask client of CAROTE's distributed jobs (datasets, sweeps): a local cluster or a scheduler.

Both the dataset generator (:mod:`carote.datasets.generate`) and the contact sweep
(:mod:`carote.experiments.contact_sweep`) run one task per unit of work on
``dask.distributed``: by default a ``LocalCluster`` of single-threaded worker processes bound to
127.0.0.1 (its dashboard on a free port, so two jobs on one machine do not clash on 8787), or an
existing cluster at ``--scheduler tcp://host:8786``. Dask is imported only here, when a job
opens its client (extra ``dataset``).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

from carote.errors import ConfigurationError

__all__ = ["dask_client"]


@contextmanager
def dask_client(workers: int | None, scheduler: str | None) -> Iterator[tuple[Any, str]]:
    """``(client, name)`` of a local cluster or of the scheduler at ``scheduler``; closed on exit.

    Args:
        workers: Worker processes of the local cluster (``None``: one per core); ignored when
            ``scheduler`` is given.
        scheduler: Address of an existing Dask scheduler, e.g. ``tcp://host:8786``.

    Yields:
        The ``distributed.Client`` and a name for summaries (``local:K`` or the address).

    Raises:
        ConfigurationError: The scheduler cannot be reached (naming ``--scheduler``).
    """
    from distributed import Client, LocalCluster

    with ExitStack() as stack:
        if scheduler is not None:
            try:
                client = stack.enter_context(Client(scheduler, timeout="10s"))  # type: ignore[no-untyped-call]
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigurationError(
                    f"--scheduler {scheduler!r}: cannot reach a Dask scheduler there ({exc})"
                ) from exc
            yield client, scheduler
            return
        count = workers or os.cpu_count() or 1
        cluster = stack.enter_context(
            LocalCluster(  # type: ignore[no-untyped-call]
                n_workers=count,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # a free port for the scheduler's HTTP server (None still takes 8787, and a
                # second job on the machine then warns of the clash)
                dashboard_address=":0",
            )
        )
        client = stack.enter_context(Client(cluster))  # type: ignore[no-untyped-call]
        yield client, f"local:{count}"
