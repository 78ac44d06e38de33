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

__all__ = ["IMPORTED_AT", "GraspAffordanceError", "InputError", "UnreachableError", "__version__"]
