"""The one root exception of the package.

Expected failures (an IK target that does not converge, a rollout that fails) are results, not
exceptions. Exceptions are for bad input: a missing or corrupt file, an unknown name, a wrong shape.
Every message says what would have been valid, so that the CLI can print it as a single line.
"""

from __future__ import annotations


class GraspAffordanceError(Exception):
    """Root of every error this package raises on purpose."""


class InputError(GraspAffordanceError):
    """A file, name, shape or value given by the user is not usable."""


class UnreachableError(GraspAffordanceError):
    """No arm configuration could be found for the requested object (out of reach or blocked)."""


__all__ = ["GraspAffordanceError", "InputError", "UnreachableError"]
