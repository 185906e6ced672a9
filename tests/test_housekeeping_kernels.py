"""Ahead-of-time compilation of the numba kernels (``make run`` calls it after installing)."""

from __future__ import annotations

import math
import subprocess
import sys

from carote.compile_kernels import compile_kernels
from carote.redundancy._sns_kernel import sns_stack_kernel


def test_compile_kernels_compiles_the_sns_kernel_and_returns_the_seconds_spent() -> None:
    seconds = compile_kernels()
    assert math.isfinite(seconds)
    assert seconds >= 0.0
    # The stack loop that sns_stack calls is compiled for its types (the level loops inside it).
    assert len(sns_stack_kernel().signatures) >= 1
    assert compile_kernels() < 1.0  # already in memory: no compilation the second time


def test_compile_kernels_runs_as_a_module() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "carote.compile_kernels"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.startswith("carote: numba kernels ready in ")
    assert done.stdout.rstrip().endswith(" s")
