"""The command line, plots, rerun views and benchmarks (the outermost layer)."""

from grasp_affordance.cli.main import COMMANDS, build_parser, main

__all__ = ["COMMANDS", "build_parser", "main"]
