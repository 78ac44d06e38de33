"""Every name the package accepts for a choice, in one place: a ``Literal`` type and its tuple of values each,
and the one check of which learner goes with which optimism.

It imports nothing heavy, so the command line draws its ``choices`` from here and ``--help`` stays instant;
configs, factories and the tasks all check against these same tuples.
"""

from __future__ import annotations

import typing
from typing import Literal

from grasp_affordance.errors import InputError

TaskName = Literal["door", "lever", "slide"]
"""The paper's three tasks."""
RunTaskName = Literal["door", "lever", "slide", "candidates"]
"""What a run trains: one of the paper's tasks, or ``candidates``, the task a candidate set's own object makes
(open its joint past a threshold, or lift it)."""
CANDIDATES_TASK: Literal["candidates"] = "candidates"
"""The task built from a candidate set's object."""
DEFAULT_LIFT_HEIGHT_M = 0.1
"""Height [m] a rigid object must be raised above its start for success in its lift task."""
RewardName = Literal["progress", "dense"]
"""The submission's progress reward, or the authors' final ``-|goal - q|``."""
LearnerName = Literal["random", "binary", "ivf", "weighted"]
"""The initiation learners: uniform starts, the baseline classifier, the IVF, the IVF-weighted classifier."""
OptimismName = Literal["none", "count", "competence"]
"""The optimism bonuses of Section 3.3."""
CountKey = Literal["start", "grasp"]
"""What a count bonus counts: executions per start configuration, or per grasp."""
DeviceName = Literal["cpu", "cuda"]
"""Where the networks live."""
ProtocolName = Literal["project", "paper"]
"""Which set of settings a run starts from: the project's defaults, or the paper's (and the authors' code's)."""
EvalPolicyName = Literal["greedy", "behaviour"]
"""What acts in an evaluation rollout: the policy without noise, or the behaviour policy with its Gaussian noise
(the authors' loop had no evaluation mode)."""
TipForces = Literal["symlog", "raw"]
"""How the fingertip forces enter the observation: ``symlog`` of newtons, or raw newtons (the authors')."""

TASK_NAMES: tuple[TaskName, ...] = typing.get_args(TaskName)
RUN_TASK_NAMES: tuple[RunTaskName, ...] = typing.get_args(RunTaskName)
REWARD_NAMES: tuple[RewardName, ...] = typing.get_args(RewardName)
LEARNER_NAMES: tuple[LearnerName, ...] = typing.get_args(LearnerName)
OPTIMISM_NAMES: tuple[OptimismName, ...] = typing.get_args(OptimismName)
COUNT_KEYS: tuple[CountKey, ...] = typing.get_args(CountKey)
DEVICES: tuple[DeviceName, ...] = typing.get_args(DeviceName)
PROTOCOL_NAMES: tuple[ProtocolName, ...] = typing.get_args(ProtocolName)
EVAL_POLICY_NAMES: tuple[EvalPolicyName, ...] = typing.get_args(EvalPolicyName)
TIP_FORCE_MODES: tuple[TipForces, ...] = typing.get_args(TipForces)


def check_one_of(what: str, value: object, valid: tuple[str, ...]) -> None:
    """``InputError`` naming the valid values unless ``value`` is one of them."""
    if value not in valid:
        raise InputError(f"{what} {value!r} is not known; valid: {', '.join(valid)}")


def check_learner(name: str, optimism: str) -> None:
    """``InputError`` unless ``name`` with ``optimism`` is a learner there is: both known, no bonus for ``random``
    (it has no estimate to add one to), no competence progress for ``binary`` (it has no IVF)."""
    check_one_of("initiation learner", name, LEARNER_NAMES)
    check_one_of("optimism", optimism, OPTIMISM_NAMES)
    if name == "random" and optimism != "none":
        raise InputError("the random learner takes no optimism: use optimism 'none'")
    if name == "binary" and optimism == "competence":
        raise InputError("competence progress needs an IVF: use it with 'ivf' or 'weighted', or use 'count'")


def default_optimism(learner: str) -> OptimismName:
    """The optimism a learner gets when none is given: ``none`` for ``random`` (it takes none) and ``binary``
    (Figure 3's baseline classifier), the paper's ``count`` for ``ivf`` and ``weighted``."""
    return "none" if learner in ("random", "binary") else "count"


def valid_learner(name: str, optimism: str) -> bool:
    """Whether :func:`check_learner` accepts the pair."""
    try:
        check_learner(name, optimism)
    except InputError:
        return False
    return True


__all__ = [
    "CANDIDATES_TASK",
    "COUNT_KEYS",
    "DEFAULT_LIFT_HEIGHT_M",
    "DEVICES",
    "EVAL_POLICY_NAMES",
    "LEARNER_NAMES",
    "OPTIMISM_NAMES",
    "PROTOCOL_NAMES",
    "REWARD_NAMES",
    "RUN_TASK_NAMES",
    "TASK_NAMES",
    "TIP_FORCE_MODES",
    "CountKey",
    "DeviceName",
    "EvalPolicyName",
    "LearnerName",
    "OptimismName",
    "ProtocolName",
    "RewardName",
    "RunTaskName",
    "TaskName",
    "TipForces",
    "check_learner",
    "check_one_of",
    "default_optimism",
    "valid_learner",
]
