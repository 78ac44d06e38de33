"""Compiled MuJoCo models kept between processes: an env's model is loaded from a binary (``.mjb``) file when the
same XML was compiled before.

Compiling a task's XML processes every mesh of the arm, gripper and object (about a second); loading the binary
takes milliseconds. The key is the XML itself, the size and modification time of every file it references, and
MuJoCo's version, so an edited mesh or another MuJoCo compiles anew. An XML that references a file this process
cannot find by its name as written (a relative path, say) is always compiled, never cached.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import mujoco

from grasp_affordance.atomic import atomic_path
from grasp_affordance.cache import cache_dir

_FILES = re.compile(r'file="([^"]+)"')


def model_key(xml: str) -> str | None:
    """The cache key (hex) of the model ``xml`` compiles to; ``None`` when a file it references is not found."""
    digest = hashlib.sha256(xml.encode())
    digest.update(mujoco.__version__.encode())
    for name in sorted(set(_FILES.findall(xml))):
        path = Path(name)
        if not path.is_absolute() or not path.is_file():
            return None
        stat = path.stat()
        digest.update(f"{name}:{stat.st_size}:{stat.st_mtime_ns}".encode())
    return digest.hexdigest()


def compile_model(xml: str, folder: Path | None = None) -> mujoco.MjModel:
    """``mujoco.MjModel.from_xml_string(xml)``, through the binary cache in ``folder`` (default: the machine-wide
    ``cache_dir("models")``). An unreadable cache entry is compiled again; a cache that cannot be written only
    costs the time."""
    key = model_key(xml)
    if key is None:
        return mujoco.MjModel.from_xml_string(xml)
    path = (folder or cache_dir("models")) / f"{key}.mjb"
    if path.is_file():
        try:
            return mujoco.MjModel.from_binary_path(str(path))
        except ValueError:
            pass
    model = mujoco.MjModel.from_xml_string(xml)
    try:
        with atomic_path(path) as tmp:
            mujoco.mj_saveModel(model, str(tmp), None)
    except OSError:
        pass
    return model


__all__ = ["compile_model", "model_key"]
