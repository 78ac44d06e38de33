"""A wheel carries the shipped candidate sets, and the tasks of a non-editable install find them there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

from grasp_affordance.vocabulary import TASK_NAMES

ROOT = Path(__file__).resolve().parents[1]
SOURCES = (
    "pyproject.toml",
    "setup.py",
    "MANIFEST.in",
    "README.md",
    "LICENSE",
    "grasp_affordance",
    "hrl",
    "candidates",
)
"""What a build reads (copied, so that building leaves nothing in the working tree)."""


def test_a_wheel_carries_the_shipped_sets_and_its_tasks_find_them(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif path.is_file():
            shutil.copyfile(path, src / name)
    dist = tmp_path / "dist"
    build = [
        sys.executable,
        "-m",
        "pip",
        "wheel",
        "--no-deps",
        "--no-build-isolation",
        "-q",
        "-w",
        str(dist),
        str(src),
    ]
    subprocess.run(build, check=True, capture_output=True, timeout=300)
    (wheel,) = dist.glob("grasp_affordance-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for task in TASK_NAMES:
        assert f"grasp_affordance/shipped_candidates/{task}.npz" in names
        assert (ROOT / "candidates" / f"{task}.npz").read_bytes() == zipfile.ZipFile(wheel).read(
            f"grasp_affordance/shipped_candidates/{task}.npz"
        )
    # A pure-Python wheel unpacked is an installed copy; it goes first on the path, away from this checkout.
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    probe = (
        "import gymnasium, grasp_affordance.envs as envs; "
        "paths = [envs.default_candidates_path(t) for t in envs.TASK_NAMES]; "
        "env = gymnasium.make('grasp_affordance/Lever-v0'); "
        "print(*paths, len(env.unwrapped.candidates), sep='\\n')"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    done = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=tmp_path,
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    *paths, count = done.stdout.strip().splitlines()
    assert [Path(p) for p in paths] == [
        site / "grasp_affordance" / "shipped_candidates" / f"{t}.npz" for t in TASK_NAMES
    ]
    assert count == "250"
