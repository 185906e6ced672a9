"""Bind a kernel module's plain-Python loops to their numba-compiled versions, once per process.

Every ``_*_kernel.py`` module writes its loops as plain Python and compiles them on first use
(``numba.njit(cache=True, nogil=True)``, so later processes load the machine code from disk).
:func:`jit_in_place` does that for all of them: it replaces each named function in the module's
namespace by its compiled dispatcher, callees first, so that the functions compiled after a
callee call it as compiled code. The table it fills is published whole and under a lock, so two
threads (a Dask worker's, the console's) never see it half-filled.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["jit_in_place"]

#: Re-entrant: a module's compilation may first compile the kernels it calls in other modules.
_LOCK = threading.RLock()


def jit_in_place(
    namespace: dict[str, Any], names: Sequence[str], compiled: dict[str, Callable[..., Any]]
) -> dict[str, Callable[..., Any]]:
    """Compile ``names`` of ``namespace`` into ``compiled`` if it is empty; return ``compiled``.

    Args:
        namespace: The kernel module's ``globals()``.
        names: Its functions to compile, each after the functions it calls.
        compiled: The module's table of compiled functions (filled once, all at a time).
    """
    if compiled:
        return compiled
    with _LOCK:
        if not compiled:
            import numba

            jit = numba.njit(cache=True, nogil=True)
            built: dict[str, Callable[..., Any]] = {}
            for name in names:
                namespace[name] = built[name] = jit(namespace[name])
            compiled.update(built)
    return compiled
