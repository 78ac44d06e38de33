"""What a run ran on besides its settings: the code version, and the record a run keeps of its inputs.

``config.json`` holds the settings (``config``) and, beside them, a ``provenance`` block. Every runner's holds
``code``, the code version of each session that trained the run with the episode it started from (written by
the run engine); a manipulation run's also holds the environment it was built with (every ``EnvConfig`` field:
horizon, reward, fingertip-force transform, controller backend, torque rate limiter, ...) and the candidate file
and its content hash. A resumed manipulation run must find the same environment.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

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


def record_code_session(run: RunDir, episode: int) -> None:
    """Append this session's :func:`code_version`, training from ``episode`` on, to ``run``'s provenance."""
    provenance = run.provenance()
    sessions = [*provenance.get("code", []), {**code_version(), "from_episode": episode}]
    run.write_provenance({**provenance, "code": sessions})


__all__ = ["PACKAGE_DIR", "code_version", "record_code_session"]
