"""``DSCConfig``: everything one deep-skill-chaining run depends on (stored in the run's ``config.json``).

Defaults are the paper's Section 4.3 and Table 2 where it speaks, the authors' AntMaze code where it is silent
(``../shared/specs/hrl-experiments.md`` §4), and the paper where the two disagree, except the refit schedule and
the TD3 schedule, which follow the code for the reasons their settings give; the README's differences list
names each such choice.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import ClassifierConfig, IVFConfig
from grasp_affordance.learning import TD3Config
from grasp_affordance.vocabulary import check_one_of
from hrl.antmaze import AntMazeConfig, PointMazeConfig

DSCEnvName = Literal["antmaze-medium", "pointmaze"]
DSC_ENVS: tuple[DSCEnvName, ...] = ("antmaze-medium", "pointmaze")
InitiationName = Literal["binary", "ivf", "weighted"]
INITIATIONS: tuple[InitiationName, ...] = ("binary", "ivf", "weighted")
GoalSampling = Literal["argmax", "proportional"]
RefitSchedule = Literal["episode", "execution"]
REFIT_SCHEDULES: tuple[RefitSchedule, ...] = ("episode", "execution")
TD3Schedule = Literal["transition", "step"]
TD3_SCHEDULES: tuple[TD3Schedule, ...] = ("transition", "step")


def dsc_td3() -> TD3Config:
    """The shared goal-conditioned TD3 (UVFA) of the AntMaze runs: Table 2 plus the authors' exploration σ 0.1
    and their start of learning once the replay holds more than one batch."""
    return TD3Config(exploration_sigma=0.1, learning_starts=257, batch_size=256, buffer_size=1_000_000)


def dsc_ivf() -> IVFConfig:
    """The goal-conditioned IVF: twin sigmoid critics (value = their minimum), batch 32, lr 1e-4, τ 5e-3.

    Timescale γ = 1 (the paper) with every execution's end terminal, so ``V(s, g)`` is the probability of
    reaching ``g`` within one execution (the authors: γ 0.99, bootstrapping through time-outs). Every
    transition is stored under two goals (pursued and hindsight), so half an update per stored transition is
    the authors' one update per env step.
    """
    return IVFConfig(
        n_critics=2,
        gamma=1.0,
        timeout_terminal=True,
        learning_starts=64,
        updates_per_transition=0.5,
        max_updates=1000,
        threshold=0.5,
    )


def dsc_classifier() -> ClassifierConfig:
    """The per-option classifier: 128-128 MLP, the start plus the last 50 states of a success as positives
    and the start of a failure as the one negative, 1000 trajectories of each kept, re-created at every refit
    and trained 3 epochs (the paper; the authors' code ran 5) in batches of 128 at lr 1e-3."""
    return ClassifierConfig(
        hidden=(128, 128),
        examples="start_and_tail",
        tail=50,
        max_positive_trajectories=1000,
        max_negative_trajectories=1000,
        reinitialize=True,
        epochs=3,
        batch_size=128,
        lr=1e-3,
        threshold=0.5,
    )


def env_defaults(env: str) -> dict[str, Any]:
    """Settings that differ by task: the point maze's corridor is metres long, not tens of metres, so its
    episodes, executions and kept tails are shorter and its classifier batches smaller."""
    if env != "pointmaze":
        return {}
    return {
        "episode_steps": 100,
        "option_horizon": 10,
        "classifier": replace(dsc_classifier(), tail=10, batch_size=32),
    }


@dataclass(frozen=True)
class DSCConfig:
    """One robust-DSC run (Section 4.3) with one kind of initiation learner."""

    env: DSCEnvName = "antmaze-medium"
    """Task: ``antmaze-medium`` (the paper's) or ``pointmaze`` (a 2-D point in a small maze, for tests)."""
    initiation: InitiationName = "weighted"
    """Each option's initiation learner: ``binary`` classifier, ``ivf`` (max over its subgoals of
    ``V(s, g)`` above the threshold) or ``weighted`` (the classifier with Eq. 1 weights from the IVF)."""
    seed: int = 0
    """Seeds every network and random stream of the run."""
    episodes: int = 300
    """Training episodes; a resumed run may raise it. 300 is the gate run's budget (issue 22): the paper's text
    gives no episode count for Figure 5 (its axis is in the image only) and the authors' code defaults to 150."""
    episode_steps: int = 1000
    """Env steps per episode, shared by all option executions in it."""
    option_horizon: int = 200
    """Env steps per option execution (every option, the global one included)."""
    tolerance_m: float = 0.5
    """A goal is reached when the xy position is within this distance [m] (the paper's 0.5; the authors' code
    used 0.6)."""
    gestation: int = 5
    """Successful executions before an option's own initiation set takes over (the paper's 5)."""
    optimistic_threshold: float = 0.5
    """An option may start where its initiation probability exceeds this."""
    pessimistic_threshold: float = 0.75
    """A child option's subgoal region is where its parent's probability exceeds this."""
    improvement_prior: bool = True
    """``weighted``: positives keep weight 1 (Table 2 has it on for DSC; the authors' good runs)."""
    goal_sampling: GoalSampling = "argmax"
    """Subgoal of an execution among the parent's positives in its region: the most reachable one by the
    value function (``argmax``, the paper) or one drawn in proportion to it (``proportional``, the authors'
    logged runs)."""
    max_subgoals: int = 64
    """Parent positives considered as subgoals (a random subset when there are more)."""
    epsilon_young: float = 0.8
    """Probability of a uniformly random action while the option has at most ``epsilon_successes`` successes."""
    epsilon_mature: float = 0.2
    """Probability of a uniformly random action afterwards."""
    epsilon_successes: int = 3
    """Successes after which ``epsilon_mature`` applies (the global option's successes are its executions
    that reach the task goal)."""
    true_start_every: int = 10
    """Every this-many-th episode starts at the true start; the others at a uniformly random free xy."""
    eval_every: int = 10
    """Every this many episodes, one greedy, learning-free rollout from the true start (the success curve)."""
    size_grid_m: float = 1.0
    """Spacing [m] of the xy grid over free space on which initiation-set sizes are measured."""
    refit: RefitSchedule = "episode"
    """When classifiers refit: ``episode``, every option's once per episode, after the IVF's update (the
    authors' code), or ``execution``, the executed option's after each of its executions (the paper's
    Algorithm 2, line 12). ``episode`` refreshes the Eq. 1 weights of options that are no longer executed,
    whose IVF values keep changing, and refits a parent that its children's executions end in but that is
    itself not run; with ``execution`` such a parent's region stays as it was and the chain below it stalls."""
    td3_updates: TD3Schedule = "transition"
    """TD3 gradient steps: ``transition``, one per stored transition, so two per env step (the pursued goal
    during the execution, the hindsight goal at its end; the authors' code), or ``step``, one per env step
    (Table 2's one iteration per time step; the hindsight copies are stored without a step of their own),
    which halves the updates, 85 % of an ant episode's time. The default is the code's: it is what produced
    the authors' Figure 5, and no ant run here has reached the goal yet, so a run with D4RL's ant should not
    also halve the policy's learning; ``step`` is to be measured against it."""
    td3: TD3Config = field(default_factory=dsc_td3)
    """The shared goal-conditioned policy (its gradient steps per env step: ``td3_updates``)."""
    ivf: IVFConfig = field(default_factory=dsc_ivf)
    """The shared goal-conditioned IVF (``ivf`` and ``weighted``)."""
    classifier: ClassifierConfig = field(default_factory=dsc_classifier)
    """Per-option classifiers (``binary`` and ``weighted``)."""
    antmaze: AntMazeConfig = field(default_factory=AntMazeConfig)
    """Ant settings (``antmaze-medium``)."""
    pointmaze: PointMazeConfig = field(default_factory=PointMazeConfig)
    """Point settings (``pointmaze``)."""
    checkpoint_every: int = 10
    """Write a checkpoint every this many episodes (and after the last)."""
    keep_checkpoints: int = 1
    """Newest checkpoints kept on disk."""
    torch_threads: int = 1
    """Torch intra-op threads."""

    def __post_init__(self) -> None:
        check_one_of("env", self.env, DSC_ENVS)
        check_one_of("initiation", self.initiation, INITIATIONS)
        check_one_of("goal_sampling", self.goal_sampling, ("argmax", "proportional"))
        check_one_of("refit", self.refit, REFIT_SCHEDULES)
        check_one_of("td3_updates", self.td3_updates, TD3_SCHEDULES)
        if self.seed < 0:
            raise InputError(f"seed must be >= 0, got {self.seed}")
        for name in (
            "episodes",
            "episode_steps",
            "option_horizon",
            "max_subgoals",
            "true_start_every",
            "eval_every",
            "checkpoint_every",
            "keep_checkpoints",
            "torch_threads",
        ):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("tolerance_m", "size_grid_m"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be > 0 [m], got {getattr(self, name)}")
        if self.gestation < 0 or self.epsilon_successes < 0:
            raise InputError("gestation and epsilon_successes must be >= 0")
        for name in ("epsilon_young", "epsilon_mature"):
            if not 0 <= getattr(self, name) <= 1:
                raise InputError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not 0 <= self.optimistic_threshold <= self.pessimistic_threshold <= 1:
            raise InputError(
                "need 0 <= optimistic_threshold <= pessimistic_threshold <= 1, got "
                f"{self.optimistic_threshold}, {self.pessimistic_threshold}"
            )

    @property
    def name(self) -> str:
        """Run name used by sweeps: ``<env>_<initiation>_s<seed>``."""
        return f"{self.env}_{self.initiation}_s{self.seed}"


__all__ = [
    "DSC_ENVS",
    "INITIATIONS",
    "REFIT_SCHEDULES",
    "TD3_SCHEDULES",
    "DSCConfig",
    "DSCEnvName",
    "GoalSampling",
    "InitiationName",
    "RefitSchedule",
    "TD3Schedule",
    "dsc_classifier",
    "dsc_ivf",
    "dsc_td3",
    "env_defaults",
]
