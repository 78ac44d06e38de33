"""A TD3 learner in a process of its own: it owns the replay buffer and the optimisation, and answers the
process that collects experience over a socket (``grasp_affordance.runs.updates`` holds the schedule).

The worker is a fresh interpreter started by :class:`grasp_affordance.worker_process.WorkerProcess`; it imports
only this package's learning layer. Messages are plain pickles (tuples):
``("add", obs, action, reward, next_obs, terminal)`` and ``("skip",)`` for each env step, answered with the
actor's version (actor updates so far) after writing the actor's parameters into shared-memory slot
``step mod 2`` when they changed; ``("sync",)`` answered with the update losses since the last sync;
``("state",)`` and ``("load", state, slot_versions)``. The worker exits when the socket closes.
"""

from __future__ import annotations

import os
import tempfile
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.learning.networks import set_torch_threads
from grasp_affordance.learning.replay import ReplayBuffer
from grasp_affordance.learning.td3 import TD3
from grasp_affordance.worker_process import receive_message as _recv
from grasp_affordance.worker_process import send_message as _send


def take_updates(
    agent: TD3, replay: ReplayBuffer, rng: np.random.Generator, losses: dict[str, list[float]]
) -> None:
    """``cfg.updates_per_step`` TD3 updates once ``replay`` holds ``cfg.learning_starts`` transitions, their
    losses appended to ``losses``."""
    cfg = agent.cfg
    if len(replay) < cfg.learning_starts:
        return
    for _ in range(cfg.updates_per_step):
        for k, v in agent.update(replay.sample(cfg.batch_size, rng, agent.device)).items():
            losses.setdefault(k, []).append(v)


def store_transition(
    replay: ReplayBuffer, obs: Any, action: Any, reward: float, nxt: Any, terminal: bool
) -> None:
    """Add one transition to ``replay``."""
    replay.add_batch(obs[None], action[None], np.array([reward], np.float32), nxt[None], np.array([terminal]))


def _slot_file(n: int) -> tuple[str, NDArray[np.float32]]:
    """A new file of two parameter slots ``(2, n)`` float32 in shared memory (``/dev/shm`` where there is one),
    mapped; returns its path and the mapping."""
    folder = "/dev/shm" if Path("/dev/shm").is_dir() else None
    fd, path = tempfile.mkstemp(prefix="grasp-affordance-td3-", suffix=".slots", dir=folder)
    os.close(fd)
    slots = np.memmap(path, dtype=np.float32, mode="w+", shape=(2, n))
    return path, slots


def serve(
    fd: int,
) -> None:  # pragma: no cover (runs in the worker process; tested through WorkerUpdates)
    """The worker process: answer the loop's messages on the socket ``fd`` until it closes.

    However the loop goes away (done, failed before or after configuring us, or killed), the worker exits
    quietly and removes its parameter file if the loop never took it over: the loop's own error, if any, stays
    the only thing on stderr, and nothing is left in ``/dev/shm``.
    """
    conn = Connection(fd)
    slot_path: list[str] = []
    try:
        _answer(conn, slot_path)
    except (EOFError, ConnectionError):
        for path in slot_path:
            # The loop unlinks the file once it has mapped it; it may not have lived to.
            Path(path).unlink(missing_ok=True)
        # Nothing here needs the interpreter's slow teardown.
        os._exit(0)


def _answer(conn: Connection, slot_path: list[str]) -> None:
    """Configure from the first message, then answer every further one; ``slot_path`` gets the parameter
    file's path once it exists."""
    obs_dim, act_dim, cfg, seed, device, threads, rng_state = _recv(conn)
    set_torch_threads(threads)
    agent = TD3(obs_dim, act_dim, cfg, seed=seed, device=device)
    replay = agent.make_replay()
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state
    actor = agent.actor_parameters
    path, slots = _slot_file(actor.numel())
    slot_path.append(path)
    slots[:] = actor.detach().cpu().numpy()
    in_slot = [0, 0]
    """Version of the parameters each slot holds."""
    losses: dict[str, list[float]] = {}
    steps = 0
    _send(conn, ("ready", path))
    while True:
        message = _recv(conn)
        kind = message[0]
        if kind in ("add", "skip"):
            if kind == "add":
                store_transition(replay, *message[1:])
                take_updates(agent, replay, rng, losses)
            steps += 1
            version = agent.n_updates // cfg.policy_delay
            slot = steps % 2
            if in_slot[slot] != version:
                slots[slot] = actor.detach().cpu().numpy()
                in_slot[slot] = version
            _send(conn, version)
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
            state, in_slot = message[1], list(message[2])
            agent.load_state_dict(state["agent"])
            replay.load_state_dict(state["replay"])
            rng.bit_generator.state = state["replay_rng"]
            steps = int(state["steps"])
            _send(conn, "loaded")


__all__ = ["serve", "store_transition", "take_updates"]
