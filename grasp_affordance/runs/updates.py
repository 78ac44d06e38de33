"""Where the TD3 updates of a run happen: in the training loop (``inline``), or in a worker process beside it.

Both keep the paper's schedule of ``updates_per_step`` updates per env step once the replay holds
``learning_starts`` transitions, and both are deterministic, so a run resumes exactly in either mode.

``inline`` (one core): every transition is stored and the updates run before the next env step, so step ``t``
acts with ``θ_{t-1}``, the parameters after the updates of steps ``1 .. t-1``.

``worker`` (two cores): a child process owns the replay buffer and the optimisation; the loop sends it each
transition over a socket and keeps stepping while it updates. After processing transition ``k`` the worker
answers with ``θ_k``'s version (actor updates so far) and, when the actor changed, its parameters. The behaviour
policy lags by one step: step ``t`` acts with ``θ_{t-2}`` (with one update per step: one update older than
inline), so the env step and the worker's update run at the same time. The loop waits for the worker at every
episode end (``sync``): the episode's update losses come back in order, and until the next step the agent holds
the newest ``θ_t``, so the initiation learner, the start scores and any evaluation between episodes see the
current policy, as inline. A checkpoint holds the worker's agent, replay and sampling stream plus ``θ_{t-1}``,
which the next step acts with, so a resumed run takes exactly the same actions.

The worker is a fresh interpreter (``python -c``), not a ``multiprocessing`` child, so that it never re-imports
the user's main script; it exits when the loop's end of the socket closes.

Every env step calls ``before_step`` and then either ``add`` or ``skip`` (a transition kept out of the replay).
"""

from __future__ import annotations

import pickle
import socket
import subprocess
import sys
from multiprocessing.connection import Connection
from typing import Any, Literal, Protocol

import numpy as np
import torch
from numpy.typing import NDArray

from grasp_affordance.errors import InputError
from grasp_affordance.learning import TD3, ReplayBuffer, TD3Config, set_torch_threads

UpdatesMode = Literal["inline", "worker"]
UPDATE_MODES: tuple[UpdatesMode, ...] = ("inline", "worker")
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


def _step_updates(
    agent: TD3, replay: ReplayBuffer, rng: np.random.Generator, losses: dict[str, list[float]]
) -> None:
    cfg = agent.cfg
    if len(replay) < cfg.learning_starts:
        return
    for _ in range(cfg.updates_per_step):
        for k, v in agent.update(replay.sample(cfg.batch_size, rng, agent.device)).items():
            losses.setdefault(k, []).append(v)


def _store(replay: ReplayBuffer, obs: Any, action: Any, reward: float, nxt: Any, terminal: bool) -> None:
    replay.add_batch(obs[None], action[None], np.array([reward], np.float32), nxt[None], np.array([terminal]))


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
        _store(self.replay, obs, action, reward, next_obs, terminal)
        _step_updates(self.agent, self.replay, self.rng, self._losses)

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


def _send(conn: Connection, obj: Any) -> None:
    # Plain pickle: multiprocessing's own would pass torch tensors as shared file descriptors.
    conn.send_bytes(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))


def _recv(conn: Connection) -> Any:
    return pickle.loads(conn.recv_bytes())


def _worker_main(
    fd: int,
) -> None:  # pragma: no cover (runs in the worker process; tested through WorkerUpdates)
    """The worker process: answer the loop's messages on the socket ``fd`` until it closes."""
    conn = Connection(fd)
    obs_dim, act_dim, cfg, seed, device, threads, rng_state = _recv(conn)
    set_torch_threads(threads)
    agent = TD3(obs_dim, act_dim, cfg, seed=seed, device=device)
    replay = agent.make_replay()
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state
    losses: dict[str, list[float]] = {}
    version = 0
    _send(conn, "ready")
    while True:
        try:
            message = _recv(conn)
        except EOFError:
            return
        kind = message[0]
        if kind in ("add", "skip"):
            if kind == "add":
                _store(replay, *message[1:])
                _step_updates(agent, replay, rng, losses)
            now = agent.n_updates // cfg.policy_delay
            changed = now != version
            version = now
            _send(conn, (version, agent.actor_parameters.detach().cpu().clone() if changed else None))
        elif kind == "sync":
            _send(conn, losses)
            losses = {}
        elif kind == "state":
            state = {
                "agent": agent.state_dict(),
                "replay": replay.state_dict(),
                "replay_rng": rng.bit_generator.state,
            }
            _send(conn, state)
        elif kind == "load":
            state = message[1]
            agent.load_state_dict(state["agent"])
            replay.load_state_dict(state["replay"])
            rng.bit_generator.state = state["replay_rng"]
            version = agent.n_updates // cfg.policy_delay
            _send(conn, "loaded")


class WorkerProcess:
    """The worker interpreter and the socket to it; started at once, configured when the run knows its agent.

    Starting it before the run builds its env lets its imports overlap with that.
    """

    def __init__(self) -> None:
        ours, theirs = socket.socketpair()
        code = "import sys; from grasp_affordance.runs.updates import _worker_main; _worker_main(int(sys.argv[1]))"
        with theirs:
            self.process = subprocess.Popen(
                [sys.executable, "-c", code, str(theirs.fileno())], pass_fds=[theirs.fileno()]
            )
        self.conn = Connection(ours.detach())
        self.configured = False
        """True once ``configure`` sent the agent's settings."""
        self.ready = False
        """True once the worker answered that its agent is built."""

    def configure(
        self,
        obs_dim: int,
        act_dim: int,
        cfg: TD3Config,
        seed: int,
        device: str,
        threads: int,
        rng: np.random.Generator,
    ) -> None:
        """Have the worker build its agent (the same as ``TD3(obs_dim, act_dim, cfg, seed, device)``) and its
        replay, sampling with a copy of ``rng``."""
        self.send((obs_dim, act_dim, cfg, seed, device, threads, rng.bit_generator.state))
        self.configured = True

    def send(self, message: Any) -> None:
        """Send one message."""
        _send(self.conn, message)

    def receive(self) -> Any:
        """The next answer; ``RuntimeError`` if the worker died."""
        while not self.conn.poll(1.0):
            if self.process.poll() is not None:
                raise RuntimeError(f"the TD3 worker process died (exit code {self.process.returncode})")
        try:
            return _recv(self.conn)
        except EOFError:
            raise RuntimeError("the TD3 worker process closed its connection") from None

    def wait_ready(self) -> None:
        """Return once the worker has built its agent."""
        if not self.ready:
            if self.receive() != "ready":
                raise RuntimeError("the TD3 worker process did not start")
            self.ready = True

    def close(self) -> None:
        """Close the socket; the worker exits."""
        self.conn.close()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


class WorkerUpdates:
    """Updates in a worker process (see the module docstring for the schedule), configured for ``agent``."""

    def __init__(
        self, agent: TD3, rng: np.random.Generator, seed: int, worker: WorkerProcess, threads: int
    ) -> None:
        if agent.goal_dim:
            raise InputError("worker updates serve vector observations without goals")
        self.agent = agent
        self.worker = worker
        if not worker.configured:
            worker.configure(agent.obs_dim, agent.act_dim, agent.cfg, seed, str(agent.device), threads, rng)
        self._actor = agent.actor_parameters
        initial = self._actor.detach().clone()
        self._history: dict[int, tuple[int, torch.Tensor]] = {-1: (0, initial), 0: (0, initial)}
        """``step -> (version, θ_step)`` for the last two steps the worker answered (and the start)."""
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
        self.wait_ready()
        while self._answered < step:
            version, params = self.worker.receive()
            self._answered += 1
            previous = self._history[self._answered - 1][1]
            self._history[self._answered] = (version, previous if params is None else params)
            self._history.pop(self._answered - 2, None)

    def _act_with(self, step: int) -> None:
        version, params = self._history[step]
        if version != self._version:
            self._actor.data.copy_(params)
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
        version, params = self._history[self.steps - LAG_STEPS]
        state["next_policy"] = {"actor": params.clone(), "version": version}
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
        self.wait_ready()
        self.worker.send(("load", state))
        if self.worker.receive() != "loaded":
            raise RuntimeError("the TD3 worker process did not restore its state")
        self.agent.load_state_dict(state["agent"])
        current = int(state["agent"]["n_updates"]) // self.agent.cfg.policy_delay
        lagged = state["next_policy"]
        self._history = {
            self.steps - LAG_STEPS: (int(lagged["version"]), torch.as_tensor(lagged["actor"])),
            self.steps: (current, self._actor.detach().clone()),
        }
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
    "UPDATE_MODES",
    "InlineUpdates",
    "Updates",
    "UpdatesMode",
    "WorkerProcess",
    "WorkerUpdates",
    "make_updates",
]
