"""``grasp-affordance bench TARGET``: speed benchmarks; each prints its figures and target checks.

Targets: ``env`` (one env step, lean and robosuite controllers, against its raw physics; ``--steps``,
``--task``, ``--candidates``), ``workload`` (whole training processes, start-up included, of each way to run
the TD3 updates, alternated; ``--rounds``), ``train`` (env, TD3 update, training loop, SB3 TD3; ``--steps``,
``--task``, ``--candidates``),
``candidates`` (IK, grasp sampler and full candidate sets), ``ik`` (our IK against ikpy), ``grasps`` (the
grasp sampler), ``td3`` (our TD3 update against SB3's; ``--threads``). Each target's module is imported only when it runs.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

from grasp_affordance.cli.options import Option, add_options, given
from grasp_affordance.errors import InputError

# target -> (module, function)
TARGETS: dict[str, tuple[str, str]] = {
    "env": ("grasp_affordance.bench.env", "run_env_benchmark"),
    "workload": ("grasp_affordance.bench.workload", "run_workload_benchmark"),
    "train": ("grasp_affordance.bench.train", "run_train_benchmark"),
    "candidates": ("grasp_affordance.bench.candidates", "run_candidates_benchmark"),
    "ik": ("grasp_affordance.bench.ik", "run_ik_benchmark"),
    "grasps": ("grasp_affordance.bench.grasps", "run_grasp_benchmark"),
    "td3": ("grasp_affordance.bench.td3", "run_td3_update_benchmark"),
}


OPTIONS: dict[str, Option] = {
    "steps": Option("steps", int, "env, train: steps per measurement", default="2000"),
    "task": Option("task", str, "env, train: door, lever or slide", default="env: lever, train: door"),
    "candidates": Option("candidates", str, "env, train: candidate file", default="the shipped one"),
    "threads": Option("threads", int, "td3: torch threads", default="one per core"),
    "rounds": Option("rounds", int, "workload: rounds of every mode, alternated", default="3"),
    "seed": Option("seed", int, "seed of the benchmark's random inputs", default="0"),
}
"""The options of ``bench``: keyword arguments of the targets' functions, whose own defaults (shown in
``--help``) hold when an option is not given."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench``."""
    parser.add_argument("target", metavar="TARGET", help=", ".join(TARGETS))
    add_options(parser, OPTIONS, lambda: None)


def _text(result: Any) -> str:
    if hasattr(result, "format"):
        text = result.format()
        return "\n".join(text) if isinstance(text, list) else str(text)
    values = result.as_dict() if hasattr(result, "as_dict") else vars(result)
    width = max(len(k) for k in values)
    return "\n".join(
        f"  {k.ljust(width)}  {v:.4g}" if isinstance(v, float) else f"  {k.ljust(width)}  {v}"
        for k, v in values.items()
    )


def run(args: argparse.Namespace) -> int:
    if args.target not in TARGETS:
        raise InputError(f"unknown benchmark {args.target!r}; valid: {', '.join(TARGETS)}")
    kwargs = given(args, OPTIONS)
    if args.target not in ("env", "train") and kwargs.keys() & {"steps", "task", "candidates"}:
        raise InputError("--steps, --task and --candidates belong to 'bench env' and 'bench train'")
    module_name, function_name = TARGETS[args.target]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            raise InputError(f"benchmark {args.target!r} is not part of this build") from None
        raise
    if args.target != "td3" and args.threads is not None:
        raise InputError(
            "--threads belongs to 'bench td3' ('bench train' uses the training runner's one thread)"
        )
    if args.threads is not None and args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    if args.rounds is not None and args.target != "workload":
        raise InputError("--rounds belongs to 'bench workload'")
    print(_text(getattr(module, function_name)(**kwargs)))
    return 0
