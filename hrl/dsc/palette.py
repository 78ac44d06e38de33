"""How both views of a DSC run (the rerun recording and the chain figure) name and colour the chain's options:
option ``k`` is ``goal`` for ``k = 0`` and ``option<k>`` otherwise, as in ``metrics.csv``; execution option −1 is
the global option."""

from __future__ import annotations

from hrl.dsc.option import GLOBAL

OPTION_RGB: tuple[tuple[int, int, int], ...] = (
    (214, 39, 40),
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
)
"""Colours of chain options 0, 1, 2, ... (cycled); matplotlib's tab10 without its grey, which is the global
option's (:data:`GLOBAL_RGB`)."""
GLOBAL_RGB = (127, 127, 127)
"""Colour of the global option's executions."""


def option_name(index: int) -> str:
    """``goal``, ``option<k>`` or ``global`` (for :data:`GLOBAL`), as the chain names option ``index``."""
    return "global" if index == GLOBAL else "goal" if index == 0 else f"option{index}"


def option_rgb(index: int) -> tuple[int, int, int]:
    """Colour (RGB 0-255) of option ``index`` in both views."""
    return GLOBAL_RGB if index == GLOBAL else OPTION_RGB[index % len(OPTION_RGB)]


__all__ = ["GLOBAL_RGB", "OPTION_RGB", "option_name", "option_rgb"]
