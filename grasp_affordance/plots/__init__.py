"""The paper's figures drawn from run directories (matplotlib, Agg canvas): the manipulation runs' here, other
runners' through the entry points :mod:`grasp_affordance.plots.registry` reads."""

from grasp_affordance.plots.figures import (
    REPLICATE_KEYS,
    Curve,
    RunData,
    curve_label,
    draw_curve,
    figure_grid,
    figure_initiation,
    figure_optimism,
    figure_run,
    figure_success,
    group_runs,
    legend,
    legend_room,
    line_groups,
    load_runs,
    mean_curve,
    save_figure,
    write_manipulation_figures,
)
from grasp_affordance.plots.registry import FIGURES_GROUP, FigureWriter, figure_writer, write_figures

__all__ = [
    "FIGURES_GROUP",
    "REPLICATE_KEYS",
    "Curve",
    "FigureWriter",
    "RunData",
    "curve_label",
    "draw_curve",
    "figure_grid",
    "figure_initiation",
    "figure_optimism",
    "figure_run",
    "figure_success",
    "figure_writer",
    "group_runs",
    "legend",
    "legend_room",
    "line_groups",
    "load_runs",
    "mean_curve",
    "save_figure",
    "write_figures",
    "write_manipulation_figures",
]
