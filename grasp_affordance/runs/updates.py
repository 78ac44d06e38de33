"""Where the TD3 updates of a run happen: in the training loop (``inline``), or in a worker process beside it.

Both keep the paper's schedule of ``updates_per_step`` updates per env step once the replay holds
``learning_starts`` transitions, and both are deterministic, so a run resumes exactly in either mode.

``inline`` (one core): every transition is stored and the updates run before the next env step, so step ``t``
acts with ``θ_{t-1}``, the parameters after the updates of steps ``1 .. t-1``.

``worker`` (two cores): a child process owns the replay buffer and the optimisation; the loop sends it each
transition over a socket and keeps stepping while it updates. After processing transition ``k`` the worker
writes ``θ_k``'s actor into shared-memory slot ``k mod 2`` (when it changed) and answers with its version
(actor updates so far); the loop reads a slot only while the worker cannot be writing it. The behaviour
policy lags by one step: step ``t`` acts with ``θ_{t-2}`` (with one update per step: one update older than
inline), so the env step and the worker's update run at the same time. The loop waits for the worker at every
episode end (``sync``): the episode's update losses come back in order, and until the next step the agent holds
the newest ``θ_t``, so the initiation learner, the start scores and any evaluation between episodes see the
current policy, as inline. A checkpoint holds the worker's agent, replay and sampling stream plus ``θ_{t-1}``,
which the next step acts with, so a resumed run takes exactly the same actions. The worker process itself is
``grasp_affordance.learning.td3_worker``.

Every env step calls ``before_step`` and then either ``add`` or ``skip`` (a transition kept out of the replay).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning import TD3
from grasp_affordance.learning.td3_worker import store_transition, take_updates
from grasp_affordance.vocabulary import UPDATE_MODES, UpdatesMode
from grasp_affordance.worker_process import WorkerProcess

LAG_STEPS = 1
"""How many env steps (updates) the worker mode's behaviour policy lags behind the inline one."""


class Updates(Protocol):
    """What the training loop needs from the TD3 side of a run."""

    agent: TD3
    """The agent the loop acts with (in worker mode: its actor holds the behaviour parameters)."""

    @property
    def size(self) -> int:
        """Transitions in the replay buffer."""

    def wait_ready(self) -> None:
        """Return once updates can be taken (a worker has started)."""

    def before_step(self) -> None:
        """Make ``agent`` act with this step's behaviour parameters."""

    def add(
        self, obs: NDArray[Any], action: NDArray[Any], reward: float, next_obs: NDArray[Any], terminal: bool
    ) -> None:
        """Store this step's transition and run (or schedule) its updates."""

    def skip(self) -> None:
        """End this step without a transition (it was kept out of the replay)."""

    def sync(self) -> dict[str, list[float]]:
        """Wait for every scheduled update, make ``agent`` hold the newest parameters, and return the updates'
        losses since the last ``sync``, in order."""

    def state_dict(self) -> dict[str, Any]:
        """``agent`` and ``replay`` states, plus what the mode needs."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what ``state_dict`` returned (before the first step)."""

    def close(self) -> None:
        """Release processes and shared memory."""


class InlineUpdates:
    """Updates in the loop itself (the paper's serial schedule)."""

    def __init__(self, agent: TD3, rng: np.random.Generator) -> None:
        self.agent = agent
        self.replay = agent.make_replay()
        self.rng = rng
        """The replay's sampling stream (the runner's ``replay`` generator)."""
        self._losses: dict[str, list[float]] = {}

    @property
    def size(self) -> int:
        return len(self.replay)

    def wait_ready(self) -> None:
        """Always ready."""

    def before_step(self) -> None:
        """Nothing to wait for."""

    def add(self, obs: Any, action: Any, reward: float, next_obs: Any, terminal: bool) -> None:
        store_transition(self.replay, obs, action, reward, next_obs, terminal)
        take_updates(self.agent, self.replay, self.rng, self._losses)

    def skip(self) -> None:
        """Nothing to tell anyone."""

    def sync(self) -> dict[str, list[float]]:
        losses, self._losses = self._losses, {}
        return losses

    def state_dict(self) -> dict[str, Any]:
        # The sampling stream is the runner's own ``replay`` generator, saved with the runner's streams.
        return {"agent": self.agent.state_dict(), "replay": self.replay.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.agent.load_state_dict(state["agent"])
        self.replay.load_state_dict(state["replay"])

    def close(self) -> None:
        """Nothing to release."""


class WorkerUpdates:
    """Updates in a worker process (see the module docstring for the schedule), configured for ``agent``."""

    def __init__(
        self, agent: TD3, rng: np.random.Generator, seed: int, worker: WorkerProcess, threads: int
    ) -> None:
        self.agent = agent
        self.worker = worker
        if not worker.configured:
            worker.configure(agent.obs_dim, agent.act_dim, agent.cfg, seed, str(agent.device), threads, rng)
        self._actor = agent.actor_parameters
        self._versions: dict[int, int] = {-1: 0, 0: 0}
        """``step -> version`` of ``θ_step`` for the last two steps the worker answered (and the start)."""
        self._answered = 0
        """Steps the worker has answered so far."""
        self._version = 0
        """Version of the parameters ``agent`` acts with."""
        self.steps = 0
        """Env steps told to the worker (transitions and skips)."""
        self.stored = 0
        """Transitions sent to the worker's replay."""

    @property
    def size(self) -> int:
        return min(self.stored, self.agent.cfg.buffer_size)

    def wait_ready(self) -> None:
        self.worker.wait_ready()

    def _answer_until(self, step: int) -> None:
        self.worker.wait_ready()
        while self._answered < step:
            self._answered += 1
            self._versions[self._answered] = int(self.worker.receive())
            self._versions.pop(self._answered - 2, None)

    def _act_with(self, step: int) -> None:
        # θ_step sits in slot step % 2 until the worker has processed step + 2, which it has not been sent yet.
        version = self._versions[step]
        if version != self._version:
            slots = self.worker.wait_ready()
            self._actor.data.copy_(torch.from_numpy(np.array(slots[step % 2])))
            self._version = version

    def before_step(self) -> None:
        # Step t = steps + 1 acts with θ_{t-2}: wait for the worker to have answered step t - 2.
        need = self.steps - LAG_STEPS
        self._answer_until(need)
        self._act_with(max(need, 0))

    def add(self, obs: Any, action: Any, reward: float, next_obs: Any, terminal: bool) -> None:
        self.worker.send(("add", obs, action, reward, next_obs, terminal))
        self.steps += 1
        self.stored += 1

    def skip(self) -> None:
        self.worker.send(("skip",))
        self.steps += 1

    def _ask(self, message: tuple[Any, ...]) -> Any:
        self._answer_until(self.steps)
        self.worker.send(message)
        return self.worker.receive()

    def sync(self) -> dict[str, list[float]]:
        losses: dict[str, list[float]] = self._ask(("sync",))
        self._act_with(self.steps)
        return losses

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = self._ask(("state",))
        lagged = self.steps - LAG_STEPS
        slots = self.worker.wait_ready()
        state["next_policy"] = {"actor": np.array(slots[lagged % 2]), "version": self._versions[lagged]}
        state["steps"] = self.steps
        state["stored"] = self.stored
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self.steps:
            raise InputError("worker updates can only be restored before the first step")
        missing = sorted({"replay_rng", "next_policy", "steps", "stored"} - set(state))
        if missing:
            raise InputError(f"the checkpoint was not written with worker updates (it lacks {missing})")
        self.steps, self.stored = int(state["steps"]), int(state["stored"])
        self._answered = self.steps
        self.agent.load_state_dict(state["agent"])
        current = int(state["agent"]["n_updates"]) // self.agent.cfg.policy_delay
        lagged = int(state["next_policy"]["version"])
        now, before = self.steps % 2, (self.steps - LAG_STEPS) % 2
        slots = self.worker.wait_ready()
        slots[now] = self._actor.detach().cpu().numpy()
        slots[before] = np.asarray(state["next_policy"]["actor"], dtype=np.float32)
        in_slot = [0, 0]
        in_slot[now], in_slot[before] = current, lagged
        self.worker.send(("load", state, in_slot))
        if self.worker.receive() != "loaded":
            raise RuntimeError("the TD3 worker process did not restore its state")
        self._versions = {self.steps - LAG_STEPS: lagged, self.steps: current}
        self._version = current

    def close(self) -> None:
        self.worker.close()


def make_updates(
    mode: UpdatesMode,
    agent: TD3,
    rng: np.random.Generator,
    seed: int,
    threads: int,
    worker: WorkerProcess | None = None,
) -> InlineUpdates | WorkerUpdates:
    """The ``mode``'s updates for ``agent`` (built with ``seed``), sampling with ``rng``; ``worker``: a worker
    process started earlier (configured here unless it already was), else one is started now."""
    if mode == "inline":
        return InlineUpdates(agent, rng)
    if mode == "worker":
        return WorkerUpdates(agent, rng, seed, worker or WorkerProcess(), threads)
    raise InputError(f"updates mode {mode!r} unknown; valid: {', '.join(UPDATE_MODES)}")


__all__ = [
    "LAG_STEPS",
    "InlineUpdates",
    "Updates",
    "WorkerUpdates",
    "make_updates",
]
