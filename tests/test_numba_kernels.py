"""jit_in_place: every kernel module's functions bound to compiled code, once, from any thread."""

from __future__ import annotations

import importlib.util
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from carote.numba_kernels import jit_in_place

SOURCE = """
def _square(x):
    return x * x


def _sum_of_squares(x, y):
    return _square(x) + _square(y)
"""


def _module(folder: Path) -> dict[str, Any]:
    """A kernel module's namespace, loaded from a file (numba's disk cache needs one)."""
    path = folder / "tiny_kernel.py"
    path.write_text(SOURCE)
    spec = importlib.util.spec_from_file_location(f"tiny_kernel_{id(folder)}", path)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.__dict__


def test_callees_are_bound_first_and_the_table_is_filled_once(tmp_path: Path) -> None:
    namespace = _module(tmp_path)
    python_square = namespace["_square"]
    compiled: dict[str, Callable[..., Any]] = {}
    table = jit_in_place(namespace, ("_square", "_sum_of_squares"), compiled)
    assert table is compiled
    assert set(table) == {"_square", "_sum_of_squares"}
    assert namespace["_square"] is table["_square"] is not python_square  # bound in place
    assert table["_sum_of_squares"](3.0, 4.0) == 25.0  # calls the compiled callee
    again = jit_in_place(namespace, ("_square", "_sum_of_squares"), compiled)
    assert again["_square"] is table["_square"]  # not rebuilt


def test_threads_racing_on_a_fresh_table_all_see_it_whole(tmp_path: Path) -> None:
    square = _module(tmp_path)["_square"]
    namespace: dict[str, Any] = {f"_f{i}": square for i in range(50)}
    names = tuple(namespace)
    compiled: dict[str, Callable[..., Any]] = {}
    seen: list[int] = []
    start = threading.Barrier(8)

    def worker() -> None:
        start.wait()
        seen.append(len(jit_in_place(namespace, names, compiled)))

    threads = [threading.Thread(target=worker) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert seen == [50] * 8
