"""Keep robosuite's import-time console warnings out of the user's terminal.

robosuite logs "No private macro file found!" and optional-package notices at WARNING level on every import.
When the user has no private macro file of their own we provide an in-memory one that only raises the console
log level; a real ``robosuite/macros_private.py`` always wins.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path


def quiet_robosuite(console_level: str = "ERROR") -> None:
    """Register an in-memory ``robosuite.macros_private`` if robosuite is not imported yet and has none."""
    if "robosuite" in sys.modules or "robosuite.macros_private" in sys.modules:
        return
    spec = importlib.util.find_spec("robosuite")
    if spec is None or spec.submodule_search_locations is None:
        return
    # find_spec on the submodule would import robosuite itself, so look for the file instead.
    if any((Path(loc) / "macros_private.py").exists() for loc in spec.submodule_search_locations):
        return
    private = types.ModuleType("robosuite.macros_private")
    private.CONSOLE_LOGGING_LEVEL = console_level  # type: ignore[attr-defined]
    private.FILE_LOGGING_LEVEL = None  # type: ignore[attr-defined]
    sys.modules["robosuite.macros_private"] = private


__all__ = ["quiet_robosuite"]
