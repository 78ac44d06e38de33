"""grasp-affordance: learn which grasps let a manipulation skill succeed.

Importing the top-level package is cheap; the layers live in subpackages that each re-export their API:
``models`` (the world as data), ``grasps`` and ``kinematics`` (the candidate pipeline), ``envs`` (robosuite
tasks), ``learning`` and ``initiation`` (TD3, replay, initiation learners), ``runs`` (training, evaluation,
sweeps) and ``cli`` (the command line, plots, rerun views, benchmarks).
"""

import time

IMPORTED_AT = time.monotonic()
"""When this package was first imported (``time.monotonic()``): runs count their start-up from here."""

from grasp_affordance.errors import GraspAffordanceError, InputError, UnreachableError  # noqa: E402
from grasp_affordance.quiet import quiet_robosuite  # noqa: E402

# Before any subpackage imports robosuite, so its import-time notices stay out of the terminal.
quiet_robosuite()

__version__ = "0.1.0"

_API = ("TrainConfig", "candidates_for", "evaluate_run", "rank_run", "train")
"""The one-call jobs of ``grasp_affordance.api``, reachable from the top level without importing them early."""


def __getattr__(name: str) -> object:
    if name in _API:
        from grasp_affordance import api

        return getattr(api, name)
    raise AttributeError(f"module 'grasp_affordance' has no attribute {name!r}")


__all__ = [
    "IMPORTED_AT",
    "GraspAffordanceError",
    "InputError",
    "TrainConfig",
    "UnreachableError",
    "__version__",
    "candidates_for",
    "evaluate_run",
    "rank_run",
    "train",
]
