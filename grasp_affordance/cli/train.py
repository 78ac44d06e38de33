"""``grasp-affordance train``: train a task's skill and its initiation learner into a run directory.

Without any training setting (no arguments at all, or only ``--out``, ``--rerun``, ``--no-progress``) it runs
the embedded default, :data:`DEFAULT_RUN`: a short real training of DOOR from the shipped candidates (one to
three minutes on two CPU cores) into ``--out``, or into ``runs/default`` (continued there if it exists). Every
run ends with a summary table and a PNG of its curves (``training.png`` in the run directory). ``--rerun
FILE.rrd`` records, while training, each start's initiation probability at its grasp position, the episode
outcomes and now and then a rollout of the arm, fingers and object joint (``grasp_affordance.viz.RerunHook``);
``--rerun-spawn`` and ``--rerun-connect [ADDR]`` show the same live in a new or a running rerun viewer.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

from grasp_affordance.cli.options import Option, add_options, apply, signature_defaults
from grasp_affordance.cli.options import given as options_given
from grasp_affordance.cli.parser import count_or_all, on_off
from grasp_affordance.errors import InputError
from grasp_affordance.vocabulary import (
    COUNT_KEYS,
    DEVICES,
    EVAL_POLICY_NAMES,
    LEARNER_NAMES,
    OPTIMISM_NAMES,
    PROTOCOL_NAMES,
    REWARD_NAMES,
    RUN_TASK_NAMES,
    TIP_FORCE_MODES,
    default_optimism,
)

if TYPE_CHECKING:
    from grasp_affordance.runs import TrainConfig

DEFAULT_OUT = "runs/default"
DEFAULT_RUN: dict[str, Any] = {
    "task": "door",
    "learner": "weighted",
    "optimism": "count",
    "episodes": 60,
    "eval_every": 20,
    "eval_starts": 10,
    "checkpoint_every": 20,
}
"""The embedded default run (the arguments it stands for)."""


OPTIONS: dict[str, Option] = {
    "protocol": Option(
        "protocol",
        str,
        "the settings to start from: project (these defaults) or paper (the paper's and the authors' code's: "
        "unclipped TD3 targets, their IVF schedule and heads, evaluation every 250 episodes on every start with "
        "the behaviour policy, raw fingertip forces, the seed's own candidate set with the authors' share of "
        "moving-part grasps); options given beside it are kept and listed as departures",
        PROTOCOL_NAMES,
    ),
    "task": Option(
        "task",
        str,
        "the task: a built-in one, or candidates, the task of the candidate set's own object",
        RUN_TASK_NAMES,
        default="door; with --candidates, the set's built-in task, else candidates",
    ),
    "learner": Option("learner", str, "the initiation learner", LEARNER_NAMES),
    "optimism": Option(
        "optimism",
        str,
        "the optimism bonus",
        OPTIMISM_NAMES,
        default="none for random and binary, count (the paper's) for ivf and weighted",
    ),
    "seed": Option("seed", int, "seed of everything"),
    "episodes": Option("episodes", int, "training episodes (a resumed run may raise it)"),
    "eval_every": Option("eval_every", int, "evaluate every this many episodes"),
    "eval_starts": Option(
        "eval_starts",
        count_or_all,
        "evaluate on a fixed random subset of this many starts, or 'all' for the paper's evaluation over every "
        "start",
    ),
    "eval_policy": Option(
        "eval_policy",
        str,
        "what acts in evaluation rollouts: greedy (no noise) or behaviour (with the exploration noise, as the "
        "authors evaluated)",
        EVAL_POLICY_NAMES,
    ),
    "candidates": Option(
        "candidates",
        str,
        "candidate .npz file",
        default="the shipped candidates/<task>.npz; with --protocol paper the seed's own set, made once into "
        "candidates/ beside the run directory",
    ),
    "tip_forces": Option(
        "tip_forces",
        str,
        "fingertip forces in the observation: symlog of newtons, or raw newtons",
        TIP_FORCE_MODES,
    ),
    "success_threshold": Option(
        "success_threshold",
        float,
        "task candidates, articulated object: success when the joint passes this [rad or m]",
        default="halfway from its rest to its farther limit",
    ),
    "lift_height": Option(
        "lift_height_m", float, "task candidates, rigid object: success when raised this far [m]"
    ),
    "reward": Option("reward", str, "the reward the skill trains on", REWARD_NAMES),
    "count_key": Option("count_key", str, "what the count bonus counts", COUNT_KEYS),
    "checkpoint_every": Option("checkpoint_every", int, "checkpoint every this many episodes"),
    "device": Option("device", str, "where the networks live", DEVICES),
    "threads": Option(
        "torch_threads",
        int,
        "torch threads of the TD3 updates",
        default="one per idle core this process may use",
    ),
    "max_episode_steps": Option("max_episode_steps", int, "horizon override in env steps (smoke runs)"),
    "learning_starts": Option("td3.learning_starts", int, "env steps of random actions before TD3 updates"),
    "batch_size": Option("td3.batch_size", int, "TD3 batch size"),
    "buffer_size": Option("td3.buffer_size", int, "TD3 replay capacity"),
    "critic_lr": Option("td3.critic_lr", float, "Adam learning rate of the twin critics"),
    "clip_targets": Option(
        "clip_targets",
        on_off,
        "on: clip TD3's targets to the returns the task's progress reward can give (not in the paper); off: "
        "the paper's TD3",
        default="on with the progress reward, off with the dense one",
    ),
    "critic_layer_norm": Option(
        "td3.critic_layer_norm",
        on_off,
        "on: layer-normalise the critics' hidden layers (not in the paper)",
        default="off",
    ),
}


def _defaults() -> TrainConfig:
    from grasp_affordance.runs import TrainConfig

    return TrainConfig()


RUNNING: dict[str, Option] = {
    "out": Option("out", str, "run directory", default="runs/<task>_<learner>_<optimism>_s<seed>"),
    "resume": Option("resume", bool, "continue the run in --out from its last checkpoint", switch=True),
    "rerun": Option(
        "rerun", str, "also record a rerun view of the run to this file", default="none", metavar="FILE.rrd"
    ),
    "rerun_spawn": Option(
        "rerun_spawn", bool, "show the run live in a newly spawned rerun viewer", switch=True, group="viewer"
    ),
    "rerun_connect": Option(
        "rerun_connect",
        str,
        "show the run live in the rerun viewer at ADDR (rerun+http://HOST:PORT/proxy, HOST:PORT or PORT; "
        "without ADDR the one plain `rerun` starts on this machine)",
        default="none",
        metavar="ADDR",
        group="viewer",
        bare="",
    ),
    "rerun_rollout_every": Option("rollout_every", int, "record every N-th rollout", metavar="N"),
    "no_progress": Option("no_progress", bool, "no progress bar", switch=True),
}
"""The options of ``train`` that say where and how a run goes, not what it trains (a resumed run may be given
them): the run directory and the rerun view's ``grasp_affordance.viz.RerunHook``."""


def _rerun_defaults() -> SimpleNamespace:
    """The rerun view's keyword defaults, which ``--help`` shows (imported only then: rerun is slow to load)."""
    from grasp_affordance.viz import RerunHook

    return signature_defaults(RerunHook)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``train``; every one defaults to the run's stored value with --resume."""
    add_options(parser, OPTIONS, _defaults)
    add_options(parser, RUNNING, _rerun_defaults)


def build_config(given: dict[str, Any], base: TrainConfig | None) -> TrainConfig:
    """``base`` (or, for a new run, the defaults of ``given``'s protocol) with the options in ``given`` (keyed
    like ``OPTIONS``) applied; a new run's optimism follows its learner unless given."""
    from grasp_affordance.runs import protocol_config

    if base is None:
        base = protocol_config(given.get("protocol", "project"))
        if "learner" in given and "optimism" not in given:
            given = {**given, "optimism": default_optimism(given["learner"])}
    return apply(base, given, OPTIONS)


def run(args: argparse.Namespace) -> int:
    given = options_given(args, OPTIONS)
    out, resume = args.out, bool(args.resume)
    if not given and not resume:
        given = dict(DEFAULT_RUN)
        if out is None:
            out = DEFAULT_OUT
            resume = (Path(out) / "config.json").is_file()
        settings = ", ".join(f"{k}={v}" for k, v in given.items())
        print(f"no training settings given: the default run ({settings}) into {out}")
    if resume and out is None:
        raise InputError("--resume needs --out RUN_DIR, the run to continue")
    from grasp_affordance.grasps.candidates import CandidateSet
    from grasp_affordance.runs import (
        CHECKPOINT_DIR,
        MANIPULATION,
        RunDir,
        departures,
        format_table,
        latest_checkpoint,
        load_candidates,
        train,
        with_paper_candidates,
    )
    from grasp_affordance.runs.task_env import env_config

    # The set is read once, here, and handed to the rerun view and the run.
    read: tuple[str, CandidateSet] | None = None
    if not resume and "candidates" in given and "task" not in given:
        from grasp_affordance.envs import task_of_candidates

        read = (given["candidates"], CandidateSet.load(given["candidates"]))
        given["task"] = task_of_candidates(read[1].metadata)
    config = build_config(given, MANIPULATION.stored(out) if resume and out is not None else None)
    if resume and latest_checkpoint(Path(str(out)) / CHECKPOINT_DIR) is None:
        print(f"note: {out} has no checkpoint yet, so the run starts again from episode 0", file=sys.stderr)
    out = out or f"runs/{config.name}"
    if not resume:
        # Checked before the paper protocol makes the seed's candidate set (minutes); train() checks them again.
        env_config(config)
        RunDir(Path(out)).check_new()
        # A seed's own start states are shared by every run beside this one, so that learners compare on them.
        config = with_paper_candidates(config, Path(out).parent / "candidates")
    for departure in departures(config):
        print(f"note: departs from the {config.protocol} protocol: {departure}", file=sys.stderr)
    candidates = read[1] if read is not None and read[0] == config.candidates else load_candidates(config)
    hooks = None
    if args.rerun or args.rerun_spawn or args.rerun_connect is not None:
        from grasp_affordance.viz import RerunHook

        every = {} if args.rerun_rollout_every is None else {"rollout_every": args.rerun_rollout_every}
        hooks = RerunHook(
            candidates, out=args.rerun, spawn=bool(args.rerun_spawn), connect=args.rerun_connect, **every
        )
    result = train(
        config, out, resume=resume, hooks=hooks, progress=not args.no_progress, candidates=candidates
    )
    print(format_table([{"metric": k, "value": v} for k, v in result.summary.items()]))
    from grasp_affordance.plots import figure_run  # matplotlib is slow to import: only once training is done

    figure = figure_run(
        result.run.path, result.run.path / "training.png", window=max(1, config.episodes // 10)
    )
    print(f"run directory: {result.run.path}\nplot: {figure}")
    if args.rerun:
        print(f"rerun recording: {args.rerun}")
    if hooks is not None and hooks.object_missing is not None:
        print(
            f"grasp-affordance train: rerun recording without the object: {hooks.object_missing}",
            file=sys.stderr,
        )
    return 0
