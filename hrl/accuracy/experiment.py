"""One sweep of Algorithm 1 (App. C.1): every start × option is decided, rolled out and scored.

Per episode: record each pair's initiation decision ``X = I_o(s_0)``, roll the shared policy out (with its
exploration noise, as it acts when training) and record ``Y`` (subgoal reached within ``H``); only pairs with
``X = 1`` feed the policy's replay, the IVF and the option's classifier. After the sweep the policy is
updated, then the IVF, then the classifiers. All pairs of a sweep therefore face the same policy and
initiation sets, so rolling them out in lock-step batches changes nothing.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray
from torch import Tensor

from grasp_affordance.initiation import StateView
from grasp_affordance.learning.trajectory import Trajectory
from grasp_affordance.runs.evaluation import InitiationAgreement
from hrl.accuracy.config import DEFAULT_ROLLOUT_BATCH, AccuracyConfig, encoders_for
from hrl.accuracy.initiation import OptionInitiationSets
from hrl.accuracy.memory import MemoryPlan, budgeted, plan_memory
from hrl.accuracy.relabel import hindsight_trajectory, option_trajectory, stack_goal
from hrl.domain import OptionDomain
from hrl.rainbow.agent import Rainbow


class OptionPolicy(Protocol):
    """The shared goal-conditioned option policy as the experiment uses it (Rainbow, or a scripted one)."""

    def act(self, inputs: NDArray[Any]) -> NDArray[np.int64]:
        """Actions ``(B,)`` for goal-stacked inputs, as the policy acts while training."""

    def greedy(self, inputs: Tensor) -> Tensor:
        """The policy the IVF evaluates, on tensors."""

    def observe(self, trajectory: Trajectory) -> None:
        """Take in an executed trajectory (goal-stacked)."""

    def update(self) -> dict[str, float]:
        """Learn from what was observed; scalar metrics."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned."""


SweepPhase = Literal["rollouts", "policy update", "initiation update"]


@dataclass(frozen=True)
class SweepProgress:
    """Where the sweep under way stands, as :meth:`AccuracyExperiment.episode` reports it."""

    phase: SweepPhase
    """``rollouts``, then ``policy update``, then ``initiation update`` (the shared IVF, then the classifiers)."""
    pairs_done: int
    """Scored (start, option) pairs decided and rolled out so far."""
    pairs: int
    """Scored pairs of the sweep."""
    executed: int
    """Of the pairs done, those the initiation sets admitted (their trajectories feed the learners)."""
    updates_due: int
    """Gradient steps the phase's learner takes this sweep: the Rainbow policy's, or the shared IVF's; 0 during
    the rollouts, without an IVF, and for a policy that does not count them."""


def classifier_view(state_shape: tuple[int, ...]) -> StateView:
    """What the option classifiers see of a goal-stacked input whose state has ``state_shape``: the state
    without the goal, that is the newest frame of an image stack, or the vector."""
    n_state = state_shape[0]
    if len(state_shape) == 3:
        return lambda x: x[:, n_state - 1 : n_state]
    return lambda x: x[:, :n_state]


def make_domain(cfg: AccuracyConfig) -> OptionDomain:
    """The domain ``cfg.env`` names, with its settings."""
    if cfg.env == "fourrooms":
        from hrl.fourrooms.domain import FourRoomsDomain

        return FourRoomsDomain(cfg.fourrooms)
    from hrl.montezuma.domain import MontezumaDomain

    return MontezumaDomain(cfg.montezuma, seed=cfg.seed)


class AccuracyExperiment:
    """The domain, the shared Rainbow policy and the initiation sets of one run, advanced one sweep at a time."""

    def __init__(
        self, cfg: AccuracyConfig, domain: OptionDomain | None = None, policy: OptionPolicy | None = None
    ) -> None:
        """``domain`` and ``policy`` default to ``cfg``'s domain and a Rainbow agent with ``cfg.rainbow``."""
        self.cfg = cfg
        self.domain = domain or make_domain(cfg)
        d = self.domain
        self.goals = d.option_goals()
        self.input_shape = (d.state_shape[0] + d.goal_shape[0], *d.state_shape[1:])
        self.memory: MemoryPlan = plan_memory(
            cfg, d.state_shape, d.goal_shape, d.state_dtype, d.n_options, d.horizon, own_policy=policy is None
        )
        """What the stored experience takes at most, with the replay capacities in use."""
        sized = budgeted(cfg, self.memory)
        self.agent: OptionPolicy = policy or Rainbow(
            self.input_shape, d.n_actions, sized.rainbow, seed=cfg.seed, input_dtype=d.state_dtype
        )
        images = len(d.state_shape) == 3
        self.initiation = OptionInitiationSets(
            cfg.method,
            cfg.optimism,
            d.n_options,
            self.input_shape,
            d.n_actions,
            self.agent.greedy,
            encoders_for(sized.initiation, images),
            classifier_view(d.state_shape),
            seed=cfg.seed,
            input_dtype=d.state_dtype,
        )
        self.rng = np.random.default_rng(cfg.seed)
        """The rollouts' random stream."""
        starts = d.start_states()
        self.start_inputs = [stack_goal(starts, self.goals[o]) for o in range(d.n_options)]
        """Goal-stacked input of every start for each option, ``n_options × (n_starts, *input_shape)``."""
        scored = ~d.start_satisfies()
        self.pair_starts, self.pair_options = (a.astype(np.int64) for a in np.nonzero(scored))
        """The scored (start, option) pairs, start-major as Algorithm 1 loops."""
        self.last_decisions: NDArray[np.bool_] | None = None
        """``X`` of the last sweep's pairs."""
        self.last_outcomes: NDArray[np.bool_] | None = None
        """``Y`` of the last sweep's pairs."""

    def _act(self, states: NDArray[Any], goals: NDArray[Any]) -> NDArray[np.int64]:
        return self.agent.act(stack_goal(states, goals))

    def decisions(self) -> NDArray[np.bool_]:
        """``X`` of every scored pair, ``(n_pairs,)``."""
        x = np.zeros(len(self.pair_starts), dtype=bool)
        for o in range(self.domain.n_options):
            sel = self.pair_options == o
            x[sel] = self.initiation.decide(o, self.start_inputs[o][self.pair_starts[sel]])
        return x

    def updates_taken(self) -> tuple[int, int]:
        """Gradient steps the policy (0 for a policy other than Rainbow) and the shared IVF (0 without one) have
        taken so far. Plain counters, so another thread may read them while a sweep runs."""
        policy = self.agent.n_updates if isinstance(self.agent, Rainbow) else 0
        ivf = self.initiation.ivf
        return policy, 0 if ivf is None else ivf.n_updates

    def episode(self, progress: Callable[[SweepProgress], None] | None = None) -> dict[str, float]:
        """Run one sweep and the updates after it; returns the metrics row (without the episode number).

        ``progress`` is told where the sweep stands: once the pairs are decided, after each batch of rollouts,
        and as each update phase starts. It only reads: the row is the same with it or without."""
        t0 = time.perf_counter()
        d, cfg = self.domain, self.cfg
        x = self.decisions()
        y = np.zeros_like(x)
        steps = executed = 0

        def report(phase: SweepPhase, pairs_done: int, updates_due: int = 0) -> None:
            if progress is not None:
                progress(SweepProgress(phase, pairs_done, len(x), executed, updates_due))

        report("rollouts", 0)
        batch = cfg.rollout_batch or DEFAULT_ROLLOUT_BATCH[cfg.env]
        for lo in range(0, len(x), batch):
            idx = np.arange(lo, min(lo + batch, len(x)))
            rollouts = d.rollout(self.pair_starts[idx], self.pair_options[idx], self._act, self.rng)
            for i, r in zip(idx, rollouts, strict=True):
                y[i] = r.success
                steps += len(r)
                if not x[i]:
                    continue
                executed += 1
                traj = option_trajectory(r, self.goals[r.option])
                her = hindsight_trajectory(d, r) if cfg.hindsight else None
                self.agent.observe(traj)
                if her is not None:
                    self.agent.observe(her)
                self.initiation.observe(r.option, traj, her)
            report("rollouts", int(idx[-1]) + 1)
        t1 = time.perf_counter()
        row: dict[str, float] = {
            **InitiationAgreement(x, y).measures(),
            "executed": float(executed),
            # Of the executions the initiation sets admitted, how many reached the subgoal: whether the policy
            # improves where it is allowed to practise (the rest of the sweep's successes it never learns from).
            "executed_successes": float(np.sum(x & y)),
            "env_steps": float(steps),
        }
        for o in range(d.n_options):
            sel = self.pair_options == o
            row |= {f"{k}_o{o}": v for k, v in InitiationAgreement(x[sel], y[sel]).measures().items()}
            row[f"gestating_o{o}"] = float(self.initiation.gestating(o))
        report("policy update", len(x), self.agent.n_updates_due() if isinstance(self.agent, Rainbow) else 0)
        row.update(self.agent.update())
        ivf = self.initiation.ivf
        report("initiation update", len(x), 0 if ivf is None else ivf.n_updates_due())
        row.update(self.initiation.update())
        t2 = time.perf_counter()
        row["rollout_seconds"] = t1 - t0
        row["update_seconds"] = t2 - t1
        self.last_decisions, self.last_outcomes = x, y
        return row

    def snapshot(self) -> dict[str, NDArray[Any]]:
        """Every start's initiation decision, score and IVF value per option now, plus the last sweep's ``X``
        and ``Y`` (``-1`` for pairs never scored), all ``(n_starts, n_options)``."""
        d = self.domain
        shape = (d.n_starts, d.n_options)
        decide = np.zeros(shape, dtype=bool)
        scores = np.zeros(shape)
        values = np.zeros(shape)
        for o in range(d.n_options):
            decide[:, o] = self.initiation.decide(o, self.start_inputs[o])
            scores[:, o] = self.initiation.scores(o, self.start_inputs[o])
            values[:, o] = self.initiation.values(self.start_inputs[o])
        last_x = np.full(shape, -1, dtype=np.int8)
        last_y = np.full(shape, -1, dtype=np.int8)
        if self.last_decisions is not None and self.last_outcomes is not None:
            last_x[self.pair_starts, self.pair_options] = self.last_decisions
            last_y[self.pair_starts, self.pair_options] = self.last_outcomes
        return {
            "decisions": decide,
            "scores": scores,
            "values": values,
            "sweep_decisions": last_x,
            "sweep_outcomes": last_y,
            "positions": d.start_positions(),
        }

    def state_dict(self) -> dict[str, Any]:
        """Policy and initiation learners (the run engine adds :attr:`rng` with the process-wide streams)."""
        return {"agent": self.agent.state_dict(), "initiation": self.initiation.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.agent.load_state_dict(state["agent"])
        self.initiation.load_state_dict(state["initiation"])


__all__ = [
    "AccuracyExperiment",
    "OptionPolicy",
    "SweepPhase",
    "SweepProgress",
    "classifier_view",
    "make_domain",
]
