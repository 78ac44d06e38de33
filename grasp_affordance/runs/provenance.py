"""What a run ran on besides its settings: the code version, and the record a run keeps of its inputs.

``config.json`` holds the settings (``config``) and, beside them, a ``provenance`` block. Every runner's holds
``code``, the code version of each session that trained the run with the episode it started from, and the
numeric platform it ran on (written by the run engine); a manipulation run's also holds the environment it was
built with (every ``EnvConfig`` field: horizon, reward, fingertip-force transform, controller backend, torque
rate limiter, ...) and the candidate file and its content hash. A resumed manipulation run must find the same
environment.
"""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import torch

import grasp_affordance
from grasp_affordance.runs.rundir import RunDir

PACKAGE_DIR = Path(grasp_affordance.__file__).resolve().parent
"""The installed package's folder (inside a git checkout for an editable install)."""


def code_version() -> dict[str, Any]:
    """``{"package", "commit", "dirty"}``: the package version and, when it runs from a git checkout, the
    commit and whether tracked files differ from it (``commit`` None otherwise)."""
    out: dict[str, Any] = {"package": grasp_affordance.__version__, "commit": None, "dirty": None}
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=PACKAGE_DIR, capture_output=True, text=True, timeout=10
        )
        if commit.returncode != 0:
            return out
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."],
            cwd=PACKAGE_DIR.parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return out
    out["commit"] = commit.stdout.strip()
    out["dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
    return out


def numeric_platform() -> dict[str, Any]:
    """What sets a run's float rounding besides its code and settings: the libraries' versions, the kernels
    torch dispatches to on this CPU (``cpu_capability``: AVX2 and AVX512 round differently, so a run started
    again on a CPU of the other kind parts from the first within an update), its thread count, and the CPU."""
    try:
        mujoco: str | None = importlib.metadata.version("mujoco")
    except importlib.metadata.PackageNotFoundError:
        mujoco = None
    return {
        "torch": torch.__version__,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "torch_threads": torch.get_num_threads(),
        "numpy": np.__version__,
        "mujoco": mujoco,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
    }


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def record_code_session(run: RunDir, episode: int) -> None:
    """Append this session's :func:`code_version` and :func:`numeric_platform`, training from ``episode`` on,
    to ``run``'s provenance."""
    provenance = run.provenance()
    session = {**code_version(), "platform": numeric_platform(), "from_episode": episode}
    sessions = [*provenance.get("code", []), session]
    run.write_provenance({**provenance, "code": sessions})


__all__ = ["PACKAGE_DIR", "code_version", "numeric_platform", "record_code_session"]
