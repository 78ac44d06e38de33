"""``grasp-affordance bench TARGET``: speed benchmarks; each prints its figures and target checks.

Targets: ``env`` (one env step, lean and robosuite controllers, against its raw physics), ``workload`` (whole
training processes, start-up included, inline with 1 and 2 threads, alternated), ``train`` (env, TD3 update,
training loop, SB3 TD3), ``candidates`` (IK, grasp sampler and full candidate sets), ``ik`` (our IK against
ikpy), ``grasps`` (the grasp sampler), ``td3`` (our TD3 update against SB3's). The options are the targets'
keyword arguments; ``--help`` shows which target takes which. Each target's module is imported only when it
runs (or when ``--help`` reads the defaults).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
from collections.abc import Callable, Mapping
from types import SimpleNamespace
from typing import Any

from grasp_affordance.cli.options import Option, add_options, given, signature_defaults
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
    "steps": Option("steps", int, "steps per measurement"),
    "task": Option("task", str, "door, lever or slide"),
    "candidates": Option("candidates", str, "candidate file", default="the shipped one"),
    "threads": Option("threads", int, "torch threads", default="one per core"),
    "rounds": Option("rounds", int, "rounds of every mode, alternated"),
    "episodes": Option("episodes", int, "training episodes per process"),
    "seed": Option("seed", int, "seed of the benchmark's random inputs"),
}
"""The options of ``bench``: keyword arguments of the targets' functions. Each target takes the ones its
function has; their defaults (shown in ``--help`` per target) are the function's own."""


def _function(target: str) -> Callable[..., Any]:
    module_name, function_name = TARGETS[target]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            raise InputError(f"benchmark {target!r} is not part of this build") from None
        raise
    function: Callable[..., Any] = getattr(module, function_name)
    return function


def _parameters(target: str) -> Mapping[str, inspect.Parameter]:
    return inspect.signature(_function(target)).parameters


def _defaults() -> dict[str, SimpleNamespace]:
    """Each target's keyword defaults, by target (read only when ``--help`` shows them)."""
    return {target: signature_defaults(_function(target)) for target in TARGETS}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench``."""
    parser.add_argument("target", metavar="TARGET", help=", ".join(TARGETS))
    add_options(parser, OPTIONS, _defaults)


def run(args: argparse.Namespace) -> int:
    if args.target not in TARGETS:
        raise InputError(f"unknown benchmark {args.target!r}; valid: {', '.join(TARGETS)}")
    kwargs = given(args, OPTIONS)
    for name in kwargs.keys() - _parameters(args.target).keys():
        owners = [t for t in TARGETS if name in _parameters(t)]
        flag = "--" + name.replace("_", "-")
        raise InputError(
            f"{flag} belongs to {', '.join(f'bench {t}' for t in owners)}, not bench {args.target}"
        )
    if args.threads is not None and args.threads < 1:
        raise InputError(f"--threads must be >= 1, got {args.threads}")
    text = _function(args.target)(**kwargs).format()  # a str, or its lines
    print("\n".join(text) if isinstance(text, list) else text)
    return 0
