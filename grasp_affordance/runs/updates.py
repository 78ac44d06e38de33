"""The TD3 side of a run: its replay buffer and the paper's schedule of gradient steps.

Every transition is stored and, once the replay holds ``learning_starts`` transitions, followed by
``updates_per_step`` updates before the next env step, so step ``t`` acts with ``θ_{t-1}``, the parameters
after the updates of steps ``1 .. t-1``. The updates use the run's torch threads (one per core unless set).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning import TD3


class Updates:
    """``agent``'s replay and its updates, sampling with ``rng`` (the runner's ``replay`` stream)."""

    def __init__(self, agent: TD3, rng: np.random.Generator) -> None:
        self.agent = agent
        self.replay = agent.make_replay()
        self.rng = rng
        self.schedule = agent.cfg.schedule
        """When this run's gradient steps are due (one rule for every learner: ``learning.schedule``)."""
        self._losses: dict[str, list[float]] = {}

    @property
    def size(self) -> int:
        """Transitions in the replay buffer."""
        return len(self.replay)

    def add(
        self, obs: NDArray[Any], action: NDArray[Any], reward: float, next_obs: NDArray[Any], terminal: bool
    ) -> None:
        """Store this step's transition and take its updates."""
        self.replay.add_batch(
            obs[None], action[None], np.array([reward], np.float32), next_obs[None], np.array([terminal])
        )
        batch_size = self.agent.cfg.batch_size
        for _ in range(self.schedule.due(1, len(self.replay))):
            for k, v in self.agent.update(
                self.replay.sample(batch_size, self.rng, self.agent.device)
            ).items():
                self._losses.setdefault(k, []).append(v)

    def sync(self) -> dict[str, list[float]]:
        """The updates' losses since the last ``sync``, in order."""
        losses, self._losses = self._losses, {}
        return losses

    def state_dict(self) -> dict[str, Any]:
        """``agent`` and ``replay`` states (the sampling stream is saved with the runner's streams)."""
        return {"agent": self.agent.state_dict(), "replay": self.replay.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned; a checkpoint of the retired worker process holds the same two
        entries beside its own."""
        self.agent.load_state_dict(state["agent"])
        self.replay.load_state_dict(state["replay"])


__all__ = ["Updates"]
