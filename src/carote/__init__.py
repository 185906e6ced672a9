"""CAROTE: contact-aware, robust, semi-autonomous teleoperation of mobile manipulators."""

from importlib.metadata import PackageNotFoundError, version

from carote._gl import choose_gl_platform

choose_gl_platform()  # headless offscreen rendering for MuJoCo, if it is imported after us

try:
    __version__ = version("carote")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0"

__all__ = ["__version__"]
