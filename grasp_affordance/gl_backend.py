"""MuJoCo's OpenGL backend for offscreen rendering, chosen before MuJoCo is first imported.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and defaults to GLFW, which needs a display. On a Linux
machine without one (no ``DISPLAY`` or ``WAYLAND_DISPLAY``) and with no backend chosen, :func:`choose_gl_backend`
picks OSMesa (software rendering, Debian's ``libosmesa6``, which ``scripts/setup.sh`` installs) when its
library is there, else EGL. PyOpenGL must be told the same platform (``PYOPENGL_PLATFORM``): without it
MuJoCo's OSMesa and EGL contexts fail on their first call.
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from collections.abc import Callable, MutableMapping

HEADLESS_BACKENDS = (("osmesa", "OSMesa"), ("egl", "EGL"))
"""``MUJOCO_GL`` values tried without a display, in order, with the library each one loads."""


def choose_gl_backend(
    environ: MutableMapping[str, str] | None = None,
    find_library: Callable[[str], str | None] = ctypes.util.find_library,
    platform: str = sys.platform,
) -> str | None:
    """Set ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` in ``environ`` (default ``os.environ``) for headless rendering
    when there is no display and no backend was chosen; return the backend set, or None when nothing changed.

    A ``MUJOCO_GL`` of ``osmesa`` or ``egl`` chosen by the user only gets its matching ``PYOPENGL_PLATFORM``.
    """
    env = os.environ if environ is None else environ
    chosen = env.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        if chosen in dict(HEADLESS_BACKENDS) and not env.get("PYOPENGL_PLATFORM"):
            env["PYOPENGL_PLATFORM"] = chosen
        return None
    if platform != "linux" or env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return None
    for backend, library in HEADLESS_BACKENDS:
        if find_library(library):
            env["MUJOCO_GL"] = backend
            env.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    return None


__all__ = ["HEADLESS_BACKENDS", "choose_gl_backend"]
