"""The paper's figures drawn from run directories (matplotlib, Agg canvas)."""

from grasp_affordance.plots.figures import (
    HRL_RUNNER,
    Curve,
    RunData,
    figure_accuracy,
    figure_accuracy_optimism,
    figure_grid,
    figure_initiation,
    figure_optimism,
    figure_run,
    figure_success,
    group_runs,
    load_runs,
    mean_curve,
    write_figures,
)

__all__ = [
    "HRL_RUNNER",
    "Curve",
    "RunData",
    "figure_accuracy",
    "figure_accuracy_optimism",
    "figure_grid",
    "figure_initiation",
    "figure_optimism",
    "figure_run",
    "figure_success",
    "group_runs",
    "load_runs",
    "mean_curve",
    "write_figures",
]
