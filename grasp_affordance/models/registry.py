"""Built-in task objects by name."""

from __future__ import annotations

from collections.abc import Callable

from grasp_affordance.errors import InputError
from grasp_affordance.models.door import DoorObject
from grasp_affordance.models.lever import LeverObject
from grasp_affordance.models.scene_object import SceneObject
from grasp_affordance.models.slide import SlideObject

_BUILTIN: dict[str, Callable[[], SceneObject]] = {
    "door": DoorObject,
    "lever": LeverObject,
    "slide": SlideObject,
}

OBJECT_NAMES = tuple(_BUILTIN)
"""Names ``get_object`` knows: the paper's three tasks."""


def get_object(name: str) -> SceneObject:
    """The built-in object ``name`` at its task pose; ``InputError`` listing the known names otherwise."""
    try:
        return _BUILTIN[name]()
    except KeyError:
        raise InputError(f"unknown object {name!r}; known objects are {', '.join(OBJECT_NAMES)}") from None


__all__ = ["OBJECT_NAMES", "get_object"]
