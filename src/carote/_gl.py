"""Headless OpenGL for MuJoCo's offscreen renderer, chosen before MuJoCo is imported."""

from __future__ import annotations

import ctypes.util
import os

__all__ = ["choose_gl_platform"]


def choose_gl_platform() -> str | None:
    """Set ``MUJOCO_GL`` to ``egl`` (or ``osmesa``) when it is unset and there is no display.

    Returns the platform in effect (``None``: MuJoCo's own default). An explicit ``MUJOCO_GL``
    or a ``DISPLAY`` is left alone.
    """
    if "MUJOCO_GL" in os.environ or os.environ.get("DISPLAY"):
        return os.environ.get("MUJOCO_GL")
    for platform, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = platform
            return platform
    return None
