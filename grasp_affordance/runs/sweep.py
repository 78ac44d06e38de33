"""Run a grid of runs on a local process pool or on a Ray cluster, whatever the runner.

A sweep is a *run function* plus a list of ``SweepJob`` (a name, a config, an output directory). The run
function is a module-level callable ``run_fn(config, out) -> summary`` that starts the run at ``out`` or
resumes it from its last checkpoint; the sweep only relies on the run directory layout: a job whose
``summary.json`` exists is skipped, unless its config asks for more ``episodes`` than the finished run holds
(then the run goes on from its last checkpoint to the new budget), and a job that raises is retried (it then
resumes) up to ``retries`` times before being reported failed. Ctrl-C or SIGTERM stops a sweep: each run in flight
finishes its episode and checkpoints, and none is started after it; a pool worker whose sweep died stops the same
way. The manipulation runner and the ``hrl`` runners share this code.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

from grasp_affordance.errors import InputError
from grasp_affordance.runs.checkpoint import terminate_as_interrupt
from grasp_affordance.runs.rundir import RunDir

RunFunction = Callable[[Any, Path], Mapping[str, Any]]
"""``run_fn(config, out) -> summary``: runs (or resumes) one run into ``out``; must be picklable."""


@dataclass(frozen=True)
class SweepJob:
    """One run of a sweep."""

    name: str
    """Short unique name, used in reports (``door_weighted_count_s0``)."""
    config: Any
    """Whatever the run function takes (a picklable config record)."""
    out: Path
    """The run directory."""
    keys: Mapping[str, Any] = field(default_factory=dict)
    """The grid coordinates of the run (task, learner, ...), for the final table."""


@dataclass(frozen=True)
class SweepOutcome:
    """What became of one job."""

    job: SweepJob
    """The job."""
    status: Literal["done", "skipped", "failed"]
    """``done``: ran now; ``skipped``: had finished before; ``failed``: raised on every attempt."""
    attempts: int
    """How many times the run function was called for it (0 when skipped)."""
    summary: Mapping[str, Any] | None
    """The run's summary (``None`` when it failed)."""
    error: str = ""
    """The last exception, one line, when it failed."""
    seconds: float = 0.0
    """Wall time spent on the job in this sweep, all attempts [s]."""


@dataclass(frozen=True)
class SweepConfig:
    """Where and how a sweep runs."""

    workers: int = 1
    """Runs at the same time on the local process pool (ignored with Ray, which schedules by ``cpus_per_run``)."""
    ray_address: str | None = None
    """``None``: local process pool. ``"local"``: start a Ray instance here; ``"auto"`` or ``HOST:PORT`` /
    ``ray://...``: join an existing cluster. A Ray already initialised in this process is used as it is."""
    retries: int = 1
    """Extra attempts for a run that raises; each attempt resumes from the run's last checkpoint."""
    cpus_per_run: float = 1.0
    """CPUs Ray reserves for each run."""

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise InputError(f"workers must be at least 1, got {self.workers}")
        if self.retries < 0:
            raise InputError(f"retries must be 0 or more, got {self.retries}")
        if self.cpus_per_run <= 0:
            raise InputError(f"cpus_per_run must be positive, got {self.cpus_per_run}")
        if self.ray_address is not None and not self.ray_address.strip():
            raise InputError("ray_address must be 'local', 'auto' or a cluster address, got an empty string")


def _call(run_fn: RunFunction, job: SweepJob) -> dict[str, Any]:
    try:
        return dict(run_fn(job.config, job.out))
    finally:
        if _followed_sweep is not None and os.getppid() != _followed_sweep:
            # The sweep died while this run stopped: no one will collect the result or hand over another run,
            # and the pool's worker loop would wait for one for ever.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(1)


def _one_line(exc: BaseException) -> str:
    # Ray wraps the run's exception (its message then holds the remote traceback): report the original.
    cause = getattr(exc, "cause", None)
    err = cause if isinstance(cause, BaseException) else exc
    lines = str(err).strip().splitlines()
    return f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__


def _finished(run: RunDir, job: SweepJob) -> bool:
    """Whether ``job`` has nothing left to run: its run finished, with at least the job's ``episodes`` when its
    config has them (a sweep given a larger budget takes its finished runs on to it)."""
    if not run.finished:
        return False
    wanted = getattr(job.config, "episodes", None)
    return not isinstance(wanted, int) or int(run.config().get("episodes", wanted)) >= wanted


def run_sweep(
    run_fn: RunFunction,
    jobs: Sequence[SweepJob],
    cfg: SweepConfig,
    on_outcome: Callable[[SweepOutcome], None] | None = None,
) -> list[SweepOutcome]:
    """Run every unfinished job; return one outcome per job, in the order of ``jobs``."""
    names = [j.name for j in jobs]
    if len(set(names)) != len(names):
        raise InputError("sweep job names must be unique")
    report = on_outcome or (lambda _: None)
    outcomes: dict[str, SweepOutcome] = {}
    todo: list[SweepJob] = []
    for job in jobs:
        run = RunDir(job.out)
        if _finished(run, job):
            outcomes[job.name] = SweepOutcome(job, "skipped", 0, run.read_summary())
            report(outcomes[job.name])
        else:
            todo.append(job)
    if todo:
        backend: _Backend = (
            _RayBackend(run_fn, cfg)
            if cfg.ray_address is not None
            else _PoolBackend(run_fn, min(cfg.workers, len(todo)))
        )
        # A SIGTERM to the sweep (a scheduler's, or `kill`) stops it as Ctrl-C does: its runs checkpoint first.
        with terminate_as_interrupt():
            for outcome in _drive(backend, todo, cfg.retries):
                outcomes[outcome.job.name] = outcome
                report(outcome)
    return [outcomes[j.name] for j in jobs]


class _Backend(Protocol):
    """Where the attempts run: submit one, wait for any, collect its result (raising the run's error)."""

    capacity: int | None
    """Attempts in flight at most (None: as many as there are); the rest wait here, not in the backend, so that
    an interrupted sweep starts none of them."""

    def submit(self, job: SweepJob) -> Any: ...

    def wait_any(self, handles: list[Any]) -> list[Any]: ...

    def result(self, handle: Any) -> Mapping[str, Any]: ...

    def stop(self) -> None:
        """Ask every attempt in flight to checkpoint and stop (the sweep was interrupted)."""

    def close(self) -> None: ...


def _drive(backend: _Backend, jobs: Sequence[SweepJob], retries: int) -> list[SweepOutcome]:
    attempts: dict[str, int] = {}
    seconds: dict[str, float] = {}
    running: dict[Any, tuple[SweepJob, float]] = {}
    done: list[SweepOutcome] = []
    waiting = list(jobs)
    capacity = backend.capacity or len(waiting)
    try:
        while waiting or running:
            # A process pool queues more calls than it has workers, and a queued call starts even after Ctrl-C
            # stopped the sweep; so attempts are handed over only as workers free up.
            while waiting and len(running) < capacity:
                job = waiting.pop(0)
                attempts[job.name] = attempts.get(job.name, 0) + 1
                running[backend.submit(job)] = (job, time.perf_counter())
            for handle in backend.wait_any(list(running)):
                job, started = running.pop(handle)
                summary: Mapping[str, Any] | None = None
                try:
                    summary = backend.result(handle)
                except Exception as exc:
                    error = _one_line(exc)
                seconds[job.name] = seconds.get(job.name, 0.0) + time.perf_counter() - started
                tries = attempts[job.name]
                if summary is not None:
                    done.append(SweepOutcome(job, "done", tries, summary, seconds=seconds[job.name]))
                elif tries <= retries:
                    waiting.insert(0, job)
                else:
                    done.append(SweepOutcome(job, "failed", tries, None, error, seconds[job.name]))
    except KeyboardInterrupt:
        backend.stop()
        raise
    finally:
        backend.close()
    return done


_followed_sweep: int | None = None
"""In a pool worker, the sweep's process id (set by ``_follow_the_sweep``); elsewhere (a Ray worker) ``None``."""


def _follow_the_sweep(sweep_pid: int) -> None:
    """The first thing each pool worker runs. It leaves the sweep's process group, so that a Ctrl-C at the
    terminal reaches the sweep alone, which passes one stop on to each worker (a second would stop the run before
    its checkpoint). And it stops its run as SIGTERM does, checkpoint first, once the sweep is gone without having
    said so (killed by SIGKILL, crashed): an orphaned worker would go on writing into its run directory."""
    global _followed_sweep
    _followed_sweep = sweep_pid
    if hasattr(os, "setpgid"):
        os.setpgid(0, 0)

    def watch() -> None:
        while os.getppid() == sweep_pid:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="follow-the-sweep", daemon=True).start()


class _PoolBackend:
    def __init__(self, run_fn: RunFunction, workers: int) -> None:
        self.run_fn = run_fn
        self.workers = workers
        self.capacity: int | None = workers
        self.pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        # spawn, not fork: forked children inherit torch's thread pools and robosuite's GL state half-set-up.
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_follow_the_sweep,
            initargs=(os.getpid(),),
        )

    def submit(self, job: SweepJob) -> Future[Mapping[str, Any]]:
        try:
            return self.pool.submit(_call, self.run_fn, job)
        except BrokenProcessPool:
            # A worker died hard (out of memory, a segfault): the pool is unusable, so start a fresh one.
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._new_pool()
            return self.pool.submit(_call, self.run_fn, job)

    def wait_any(self, handles: list[Any]) -> list[Any]:
        finished, _ = wait(handles, return_when=FIRST_COMPLETED)
        return list(finished)

    def result(self, handle: Any) -> Mapping[str, Any]:
        return handle.result()

    def stop(self) -> None:
        # The workers are in process groups of their own, so the sweep's stop reaches them only from here. The
        # pool keeps no public list of its processes.
        for process in list(getattr(self.pool, "_processes", {}).values()):
            if process.is_alive():
                process.terminate()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _RayBackend:
    def __init__(self, run_fn: RunFunction, cfg: SweepConfig) -> None:
        try:
            import ray
        except ImportError:
            raise InputError(
                "--ray needs Ray, the optional 'cluster' extra: pip install 'grasp-affordance[cluster]'"
            ) from None
        self.ray = ray
        if not ray.is_initialized():
            if cfg.ray_address == "local":
                ray.init(num_cpus=cfg.workers, include_dashboard=False, log_to_driver=False)
            else:
                try:
                    ray.init(address=cfg.ray_address, log_to_driver=False)
                except ConnectionError as exc:
                    raise InputError(f"cannot join the Ray cluster at {cfg.ray_address!r} ({exc})") from None
        self.run_fn = run_fn
        # The cluster schedules the attempts itself.
        self.capacity: int | None = None
        # Retries are ours (they resume the run and are reported), so Ray must not retry on its own.
        self.call = ray.remote(num_cpus=cfg.cpus_per_run, max_retries=0)(_call)

    def submit(self, job: SweepJob) -> Any:
        return self.call.remote(self.run_fn, job)

    def wait_any(self, handles: list[Any]) -> list[Any]:
        ready, _ = self.ray.wait(handles, num_returns=1)
        return list(ready)

    def result(self, handle: Any) -> Mapping[str, Any]:
        return self.ray.get(handle)

    def stop(self) -> None:
        """Nothing to pass on: Ray ends the tasks of a driver that leaves (``ray.cancel`` would do no better)."""

    def close(self) -> None:
        """The Ray instance outlives the sweep: it may be a shared cluster or the caller's."""


__all__ = ["RunFunction", "SweepConfig", "SweepJob", "SweepOutcome", "run_sweep"]
