"""The marks of the chain figure (:mod:`hrl.dsc.chain_figure`) and its legend, which lists only the marks some
panel drew, in the colours they were drawn in."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from hrl.dsc.palette import option_rgb
from hrl.dsc.snapshot import Snapshot

if TYPE_CHECKING:  # matplotlib loads when a figure is drawn
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure
    from matplotlib.typing import LineStyleType

CONTOUR_STYLES: tuple[tuple[LineStyleType, str], ...] = (("--", "black"), ("-", "white"))
"""Line style and colour of the optimistic and of the pessimistic threshold's contour."""
PATH_GREY = "0.35"
"""Colour of the episode's whole path, under the thick executions of the panel's option."""
PATH_WIDTH = 0.8
"""Line width [pt] of the episode's whole path."""
EXECUTION_WIDTH = 2.6
"""Line width [pt] of the panel's option's executions."""
CANDIDATE_COLOR = "magenta"
"""Colour of the candidate subgoals' crosses."""
MAX_ENTRIES = 8
"""The most entries :func:`add_legend` makes (the chain figure leaves room for this many)."""


def option_rgb01(index: int) -> tuple[float, float, float]:
    """:func:`hrl.dsc.palette.option_rgb` as matplotlib's 0-1 floats."""
    r, g, b = option_rgb(index)
    return r / 255, g / 255, b / 255


@dataclass(frozen=True)
class PanelMarks:
    """What one option's panel drew besides the marks every panel has (region, walls, goal, true start)."""

    option: int
    """The panel's option."""
    executed: bool
    """The option ran in the episode: its executions thick in its colour and the subgoals they pursued."""
    candidates: bool
    """The option has candidate subgoals."""
    contours: tuple[bool, bool]
    """Whether the optimistic and the pessimistic threshold's contour were drawn (the region crosses it)."""


@dataclass(frozen=True)
class LegendEntry:
    """One entry of the chain figure's legend."""

    label: str
    """Its text."""
    key: Artist | tuple[Artist, ...]
    """The mark it shows; a tuple shows its marks side by side."""


def legend_entries(snap: Snapshot, panels: list[PanelMarks]) -> list[LegendEntry]:
    """An entry for each kind of mark some panel of ``snap``'s figure drew (``panels``): the episode's path,
    the executions and the subgoals they pursued in the colour of every option that ran, side by side, the
    candidate subgoals, the goal, the true start and each threshold's contour."""
    from matplotlib.lines import Line2D

    ran = [option_rgb01(m.option) for m in panels if m.executed]
    entries = []
    if len(snap.path_xy) > 1:
        entries.append(LegendEntry("episode path", Line2D([], [], color=PATH_GREY, linewidth=PATH_WIDTH)))
    if ran:
        lines = tuple(Line2D([], [], color=c, linewidth=EXECUTION_WIDTH) for c in ran)
        crosses = tuple(
            Line2D([], [], marker="P", color=c, markeredgecolor="black", linestyle="none") for c in ran
        )
        entries += [
            LegendEntry("the option's executions", lines),
            LegendEntry("subgoals they pursued", crosses),
        ]
    if any(m.candidates for m in panels):
        candidate = Line2D([], [], marker="x", color=CANDIDATE_COLOR, linestyle="none")
        entries.append(LegendEntry("candidate subgoals", candidate))
    star = Line2D([], [], marker="*", color="gold", markeredgecolor="black", markersize=12, linestyle="none")
    square = Line2D([], [], marker="s", color="white", markeredgecolor="black", linestyle="none")
    entries += [LegendEntry("goal", star), LegendEntry("true start", square)]
    for i, name in enumerate(("optimistic", "pessimistic")):
        if any(m.contours[i] for m in panels):
            style, color = CONTOUR_STYLES[i]
            contour = Line2D([], [], color=color, linestyle=style)
            entries.append(LegendEntry(f"{name} {float(snap.thresholds[i]):g}", contour))
    return entries


def add_legend(fig: Figure, snap: Snapshot, panels: list[PanelMarks], columns: int) -> None:
    """The legend of :func:`legend_entries` below ``fig``'s panels, in ``columns`` columns."""
    from matplotlib.legend_handler import HandlerTuple

    entries = legend_entries(snap, panels)
    fig.legend(
        handles=[e.key for e in entries],
        labels=[e.label for e in entries],
        # Each mark of a tuple as wide as it needs, side by side.
        handler_map={tuple: HandlerTuple(ndivide=None, pad=0.2)},
        loc="outside lower center",
        ncol=columns,
        fontsize="small",
        facecolor="0.7",
    )


__all__ = [
    "CANDIDATE_COLOR",
    "CONTOUR_STYLES",
    "EXECUTION_WIDTH",
    "MAX_ENTRIES",
    "PATH_GREY",
    "PATH_WIDTH",
    "LegendEntry",
    "PanelMarks",
    "add_legend",
    "legend_entries",
    "option_rgb01",
]
