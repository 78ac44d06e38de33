"""MuJoCo's OpenGL backend for offscreen rendering on a machine without a display.

MuJoCo picks its GL context once, when it is imported, from ``MUJOCO_GL``: GLFW by default, which needs a
display. Choosing OSMesa or EGL at import time would cost every process (training included) about 0.2 s of
PyOpenGL loading, so the choice is made when the first renderer is made instead: :func:`ensure_headless_gl`
points MuJoCo's renderer at OSMesa (software rendering, Debian's ``libosmesa6``, which ``scripts/setup.sh``
installs) or else EGL, when MuJoCo settled on GLFW and there is no display. A backend the user chose with
``MUJOCO_GL`` before MuJoCo's import is left as it is.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import sys
from collections.abc import Callable, Mapping

HEADLESS_BACKENDS = (("osmesa", "OSMesa"), ("egl", "EGL"))
"""MuJoCo GL backends tried without a display, in order, with the library each one loads."""


def headless_backend(
    environ: Mapping[str, str] | None = None,
    find_library: Callable[[str], str | None] = ctypes.util.find_library,
    platform: str = sys.platform,
) -> str | None:
    """The backend to render with when there is no display (``environ`` has no ``DISPLAY`` or
    ``WAYLAND_DISPLAY``; Linux only): the first of ``HEADLESS_BACKENDS`` whose library is installed, else None."""
    env = os.environ if environ is None else environ
    if platform != "linux" or env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return None
    return next((backend for backend, library in HEADLESS_BACKENDS if find_library(library)), None)


def ensure_headless_gl() -> str | None:
    """Make MuJoCo's renderers use :func:`headless_backend` when MuJoCo chose GLFW and there is no display.

    Returns the backend switched to, or None when MuJoCo's own choice stands. Call it before making a
    ``mujoco.Renderer``; ``ImportError`` or ``AttributeError`` come from a backend that cannot load.
    """
    from mujoco import gl_context

    current = getattr(gl_context, "GLContext", None)
    if current is None or not current.__module__.startswith("mujoco.glfw"):
        return None
    backend = headless_backend()
    if backend is None:
        return None
    # Importing mujoco.osmesa (or .egl) sets PYOPENGL_PLATFORM for PyOpenGL, which reads it once, at that
    # import. Left set, it would pass to every child process (a sweep's workers), where robosuite picks EGL
    # for itself and MuJoCo's EGL module then refuses the inherited value: so it is put back afterwards.
    before = os.environ.get("PYOPENGL_PLATFORM")
    try:
        module = importlib.import_module(f"mujoco.{backend}")
    finally:
        if before is None:
            os.environ.pop("PYOPENGL_PLATFORM", None)
        else:
            os.environ["PYOPENGL_PLATFORM"] = before
    # MuJoCo's renderer reads this module attribute at construction; it is where MuJoCo's import put GLFW's.
    gl_context.GLContext = module.GLContext
    return backend


__all__ = ["HEADLESS_BACKENDS", "ensure_headless_gl", "headless_backend"]
