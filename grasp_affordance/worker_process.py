"""The TD3 worker's process, seen from the training loop: started first, so that its imports run while the
loop's own do.

This module imports nothing heavy (no torch, no robosuite): the command line starts the worker as its first act,
and the run configures it later with its agent's settings. The worker is a fresh interpreter (``python -c``),
not a ``multiprocessing`` child, so it never re-imports the user's main script; it runs
:func:`grasp_affordance.learning.td3_worker.serve` and exits when the socket closes. Messages are plain pickles.
Ctrl-C and SIGTERM stop the loop, never the worker under it (``WORKER_CODE``).
"""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
import sys
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from grasp_affordance.learning.td3 import TD3Config


def send_message(conn: Connection, obj: Any) -> None:
    """One message to the other end of ``conn``."""
    # Plain pickle: multiprocessing's own would pass torch tensors as shared file descriptors.
    conn.send_bytes(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))


def receive_message(conn: Connection) -> Any:
    """The next message from the other end of ``conn``."""
    return pickle.loads(conn.recv_bytes())


WORKER_CODE = (
    "import signal, sys\n"
    "for stop in (signal.SIGINT, signal.SIGTERM):\n"
    "    signal.signal(stop, signal.SIG_IGN)\n"
    "from grasp_affordance.learning.td3_worker import serve\n"
    "serve(int(sys.argv[1]))\n"
)
"""What the worker interpreter runs. Ctrl-C, ``timeout``, ``kill -- -PGID``, systemd and Slurm signal every
process of the run, and stopping is the loop's to do (it finishes its episode, checkpoints with the worker's
state, then closes the socket): the worker ignores SIGINT and SIGTERM from before its slow imports on. It stays
in the loop's process group, so that Ctrl-Z pauses both, and it ends with the loop however the loop ends, since
it exits when the socket closes."""


class WorkerProcess:
    """The worker interpreter and the socket to it; started at once, configured when the run knows its agent.

    Starting it before the run builds its env lets its imports overlap with that.
    """

    def __init__(self) -> None:
        ours, theirs = socket.socketpair()
        with theirs:
            self.process = subprocess.Popen(
                [sys.executable, "-c", WORKER_CODE, str(theirs.fileno())], pass_fds=[theirs.fileno()]
            )
        self.conn = Connection(ours.detach())
        self.configured = False
        """True once ``configure`` sent the agent's settings."""
        self.slots: NDArray[np.float32] | None = None
        """The two parameter slots the worker writes, mapped once it is ready."""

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
        send_message(self.conn, message)

    def receive(self) -> Any:
        """The next answer; ``RuntimeError`` if the worker died."""
        while not self.conn.poll(1.0):
            if self.process.poll() is not None:
                raise RuntimeError(f"the TD3 worker process died (exit code {self.process.returncode})")
        try:
            return receive_message(self.conn)
        except EOFError:
            raise RuntimeError("the TD3 worker process closed its connection") from None

    def wait_ready(self) -> NDArray[np.float32]:
        """Wait until the worker has built its agent; returns the parameter slots."""
        if self.slots is None:
            kind, path = self.receive()
            if kind != "ready":
                raise RuntimeError("the TD3 worker process did not start")
            self.slots = np.memmap(path, dtype=np.float32, mode="r+")
            # Both sides hold the mapping now: the name is not needed, and nothing is left behind on a crash.
            os.unlink(path)
        return self.slots.reshape(2, -1)

    def close(self) -> None:
        """Close the socket; the worker exits."""
        self.conn.close()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


__all__ = ["WorkerProcess", "receive_message", "send_message"]
