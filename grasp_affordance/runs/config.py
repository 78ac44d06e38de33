"""``TrainConfig``: everything one manipulation training run depends on, and its JSON round trip.

``config_to_dict`` / ``config_from_dict`` work for any frozen dataclass config (nested dataclasses, tuples,
optional values), so the ``hrl`` runners store their configs in ``config.json`` the same way.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import torch

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import LearnerConfig
from grasp_affordance.learning import TD3Config, free_cores
from grasp_affordance.vocabulary import (
    CANDIDATES_TASK,
    COUNT_KEYS,
    DEFAULT_LIFT_HEIGHT_M,
    DEVICES,
    EVAL_POLICY_NAMES,
    LEARNER_NAMES,
    OPTIMISM_NAMES,
    PROTOCOL_NAMES,
    REWARD_NAMES,
    RUN_TASK_NAMES,
    TIP_FORCE_MODES,
    CountKey,
    DeviceName,
    EvalPolicyName,
    LearnerName,
    OptimismName,
    ProtocolName,
    RewardName,
    RunTaskName,
    TipForces,
    check_learner,
    check_one_of,
    default_optimism,
    valid_learner,
)

DEFAULT_OPTIMISM = "default"
"""The optimism name in a grid that stands for each learner's own (``vocabulary.default_optimism``)."""


@dataclass(frozen=True)
class TrainConfig:
    """One run: a task's skill trained with TD3 while an initiation learner picks its start states."""

    protocol: ProtocolName = "project"
    """The set of settings the run started from: ``project`` (these defaults) or ``paper`` (the paper's and the
    authors' code's, ``grasp_affordance.runs.protocol``). Every setting is stored beside it, and the ones that
    depart from it are listed in ``summary.json``."""
    task: RunTaskName = "door"
    """Which task: ``door``, ``lever`` or ``slide``, or ``candidates``: the task the candidate set's own object
    makes (open its joint past ``success_threshold``, or lift it ``lift_height_m``)."""
    learner: LearnerName = "weighted"
    """Initiation learner: ``random`` (uniform starts), ``binary`` classifier, ``ivf``, ``weighted`` classifier."""
    optimism: OptimismName = "count"
    """Optimism bonus added to the initiation probability: ``none``, ``count`` or ``competence``."""
    seed: int = 0
    """Seeds the networks, every random stream of the runner and the environment."""
    episodes: int = 5000
    """Training episodes (the paper: 5000 for door and lever, 10000 for slide). A resumed run may raise it."""
    eval_every: int = 250
    """Evaluate (initiation accuracy, true size, success) every this many episodes, and after the last one."""
    eval_starts: int | None = 50
    """How many start states each evaluation rolls out from: a fixed random subset of this size drawn once per
    run from the seed (one rollout is up to 240 steps per start, so 50 keeps a smoke run's final evaluation to
    seconds), or ``None`` for all of them, as in the paper (250)."""
    eval_policy: EvalPolicyName = "greedy"
    """What acts in an evaluation rollout: ``greedy`` (the actor without noise) or ``behaviour`` (the actor plus
    TD3's Gaussian exploration noise, σ = ``td3.exploration_sigma``, as the authors evaluated). The noise comes
    from a generator of its own, seeded by the seed and the episode, so evaluating never changes training."""
    tip_forces: TipForces = "symlog"
    """Fingertip forces in the observation: ``symlog`` of newtons (bounded network inputs) or ``raw`` newtons
    (the authors'); see ``grasp_affordance.envs.observation``."""
    candidates: str = ""
    """Candidate file (``.npz``) of the start states; empty for the shipped ``candidates/<task>.npz`` (task
    ``candidates`` needs one)."""
    success_threshold: float | None = None
    """Task ``candidates`` with an articulated object: success when its joint passes this ([rad] hinge, [m]
    slide); None before the run starts means halfway from its rest to its farther limit, and the run stores
    the value it used. The built-in tasks have their own (door 0.3 rad, lever 0.5 rad, slide 0.2 m)."""
    lift_height_m: float = DEFAULT_LIFT_HEIGHT_M
    """Task ``candidates`` with a rigid object: success when it is raised this far above its start [m]."""
    reward: RewardName = "progress"
    """Reward the skill is trained on: ``progress`` (the paper's max-progress reward with success bonus) or
    ``dense`` (the authors' later ``-|goal - q|``)."""
    td3: TD3Config = field(default_factory=TD3Config)
    """TD3 hyper-parameters (the paper's Table 2)."""
    clip_targets: bool | None = None
    """Clip TD3's targets to the discounted returns the task's progress reward can give (``td3.target_range``,
    filled in when the run starts: ``grasp_affordance.runs.task_env.return_range``); ``None`` clips them with
    the progress reward and not with the dense one, which has no such bound. Not in the paper: on the seeds
    whose 5000-episode LEVER runs diverged without it (critics at 30× any return), every clipped run stayed
    stable and ended higher (``docs/results``); ``False`` is the paper's TD3."""
    initiation: LearnerConfig = field(default_factory=LearnerConfig)
    """Settings of the initiation learner (thresholds, classifier and IVF sizes, bonus scale, gestation)."""
    count_key: CountKey = "start"
    """What the count bonus counts: executions per ``start`` configuration, or per ``grasp`` (its 5 IK
    solutions share one count)."""
    checkpoint_every: int = 250
    """Write a checkpoint every this many episodes (and at the end and on Ctrl-C)."""
    keep_checkpoints: int = 1
    """How many of the newest checkpoints to keep on disk (each holds the whole replay buffer)."""
    device: DeviceName = "cpu"
    """Torch device of the networks: ``cpu``, or ``cuda`` where a GPU is available."""
    torch_threads: int = field(default_factory=free_cores)
    """Torch intra-op threads of the TD3 updates; by default one per core this process may run on that other work
    is not using when the run is configured (:func:`~grasp_affordance.learning.free_cores`; recorded, so a resume
    keeps it). A run alone uses the machine (1.15× one thread on 2 cores, ``docs/bench.md``); beside other work
    on every core it gets 1, where two threads measured ten times slower. A sweep sets 1: one run per core."""
    max_episode_steps: int | None = None
    """Horizon override in env steps, pregrasp included (``None``: the task's 250). For tests and smoke runs."""
    replay_max_abs: float = 1000.0
    """A transition with an observation entry beyond this magnitude (or a non-finite value) is kept out of the
    TD3 replay and counted in ``metrics.csv`` (``replay_rejected``). Every entry of a sound observation stays
    within about 90 (the fingertip forces enter as symlog)."""

    def __post_init__(self) -> None:
        check_one_of("protocol", self.protocol, PROTOCOL_NAMES)
        check_one_of("eval_policy", self.eval_policy, EVAL_POLICY_NAMES)
        check_one_of("tip_forces", self.tip_forces, TIP_FORCE_MODES)
        check_one_of("task", self.task, RUN_TASK_NAMES)
        if self.task == CANDIDATES_TASK and not self.candidates:
            raise InputError(
                f"task {CANDIDATES_TASK!r} is made from a candidate set: give candidates (a .npz file)"
            )
        if self.task != CANDIDATES_TASK and (
            self.success_threshold is not None or self.lift_height_m != DEFAULT_LIFT_HEIGHT_M
        ):
            raise InputError(
                f"task {self.task!r} has its own success test; success_threshold and lift_height_m belong to task "
                f"{CANDIDATES_TASK!r}"
            )
        if self.success_threshold is not None and not math.isfinite(self.success_threshold):
            raise InputError(f"success_threshold must be a finite number, got {self.success_threshold!r}")
        if not (math.isfinite(self.lift_height_m) and self.lift_height_m > 0):
            raise InputError(f"lift_height_m must be a finite number > 0 [m], got {self.lift_height_m!r}")
        check_learner(self.learner, self.optimism)
        check_one_of("reward", self.reward, REWARD_NAMES)
        if self.clip_targets and self.reward != "progress":
            raise InputError(
                "clip_targets needs the progress reward, whose returns are bounded; use reward 'progress'"
            )
        check_one_of("count_key", self.count_key, COUNT_KEYS)
        check_one_of("device", self.device, DEVICES)
        if self.device == "cuda" and not torch.cuda.is_available():
            raise InputError("device 'cuda' asked for, but torch sees no GPU here; use device 'cpu'")
        for name in ("episodes", "eval_every", "checkpoint_every", "keep_checkpoints", "torch_threads"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.seed < 0:
            raise InputError(f"seed must be non-negative, got {self.seed}")
        if self.eval_starts is not None and self.eval_starts < 1:
            raise InputError(f"eval_starts must be None (all starts) or at least 1, got {self.eval_starts}")
        if not self.replay_max_abs > 0:
            raise InputError(f"replay_max_abs must be > 0, got {self.replay_max_abs}")
        if self.max_episode_steps is not None and self.max_episode_steps < 1:
            raise InputError(f"max_episode_steps must be None or at least 1, got {self.max_episode_steps}")

    @property
    def name(self) -> str:
        """A short run name: ``<task>_<learner>_<optimism>_s<seed>``, the candidate file's stem standing for
        task ``candidates``."""
        task = Path(self.candidates).stem if self.task == CANDIDATES_TASK else self.task
        return f"{task}_{self.learner}_{self.optimism}_s{self.seed}"


def train_grid(
    base: TrainConfig,
    tasks: Sequence[str],
    learners: Sequence[str],
    optimisms: Sequence[str],
    seeds: Sequence[int],
) -> list[TrainConfig]:
    """Every ``task × learner × optimism × seed`` variant of ``base`` that is a valid run.

    The ``random`` baseline takes no bonus, so it runs once per task and seed with optimism ``none`` whatever
    ``optimisms`` holds; optimism ``default`` stands for each learner's own (``vocabulary.default_optimism``:
    Figure 3's grid is ``random``, ``binary`` without and ``ivf`` and ``weighted`` with the count bonus); other
    pairs that are no learner (``binary`` with ``competence``: it has no IVF) are left out, and unknown names
    are an ``InputError``.
    """
    known = {*OPTIMISM_NAMES, DEFAULT_OPTIMISM}
    unknown = sorted(set(learners) - set(LEARNER_NAMES)) + sorted(set(optimisms) - known)
    if unknown:
        raise InputError(
            f"unknown learners or optimism {unknown}; learners: {', '.join(LEARNER_NAMES)}; "
            f"optimism: {', '.join(OPTIMISM_NAMES)} or {DEFAULT_OPTIMISM}"
        )
    configs: dict[str, TrainConfig] = {}
    # Seeds outermost: a sweep that stops early has whole comparisons (every learner on seed 0 first).
    for seed in seeds:
        for task in tasks:
            for learner in learners:
                for optimism in optimisms:
                    if optimism == DEFAULT_OPTIMISM:
                        bonus: str = default_optimism(learner)
                    else:
                        bonus = "none" if learner == "random" else optimism
                    if not valid_learner(learner, bonus):
                        continue
                    c = dataclasses.replace(
                        base,
                        task=typing.cast(RunTaskName, task),
                        learner=typing.cast(LearnerName, learner),
                        optimism=typing.cast(OptimismName, bonus),
                        seed=seed,
                    )
                    configs.setdefault(c.name, c)
    if not configs:
        raise InputError("the grid is empty: give at least one task, learner, optimism and seed")
    return list(configs.values())


C = TypeVar("C")


def config_to_dict(config: Any) -> dict[str, Any]:
    """A dataclass config as JSON-ready nested dicts (tuples become lists)."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise InputError(f"expected a dataclass config, got {type(config).__name__}")
    out: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out[f.name] = config_to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = [list(v) if isinstance(v, tuple) else v for v in value]
        else:
            out[f.name] = value
    return out


def _convert(hint: Any, value: Any) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        return None if value is None else _convert(options[0], value) if len(options) == 1 else value
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if not isinstance(value, Mapping):
            raise InputError(f"{hint.__name__} must be given as a JSON object, got {value!r}")
        return config_from_dict(hint, value)
    if origin is tuple and isinstance(value, list):
        args = typing.get_args(hint)
        inner = args[0] if args else Any
        return tuple(_convert(inner, v) for v in value)
    return value


def config_from_dict(cls: type[C], data: Mapping[str, Any]) -> C:
    """Rebuild a dataclass config from ``config_to_dict``'s output; unknown keys are an ``InputError``."""
    if not dataclasses.is_dataclass(cls):
        raise InputError(f"{cls!r} is not a dataclass config")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(f"{cls.__name__} has no settings {unknown}; valid: {', '.join(sorted(names))}")
    return cls(**{k: _convert(hints[k], v) for k, v in data.items()})


__all__ = ["DEFAULT_OPTIMISM", "TrainConfig", "config_from_dict", "config_to_dict", "train_grid"]
