"""Build hook: wheels carry the shipped candidate sets of ``candidates/`` inside the package.

The sets stay in the repository's top-level ``candidates/`` folder; ``build_py`` copies them into
``grasp_affordance/shipped_candidates/``, where ``grasp_affordance.envs.default_candidates_path`` finds them
through ``importlib.resources`` in a non-editable install. Everything else is declared in ``pyproject.toml``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHIPPED = Path(__file__).resolve().parent / "candidates"
PACKAGED = Path("grasp_affordance") / "shipped_candidates"


class BuildWithCandidates(build_py):  # type: ignore[misc]
    """``build_py`` plus a copy of ``candidates/*.npz`` into the built package."""

    def run(self) -> None:
        super().run()
        target = Path(self.build_lib) / PACKAGED
        target.mkdir(parents=True, exist_ok=True)
        for path in sorted(SHIPPED.glob("*.npz")):
            shutil.copyfile(path, target / path.name)


setup(cmdclass={"build_py": BuildWithCandidates})
