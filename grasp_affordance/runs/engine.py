"""The run engine: everything a run does besides its episodes, written once for every runner.

A runner (the manipulation trainer, the hrl accuracy runner, DSC) is an :class:`Experiment`: it runs one episode,
does what follows it, hands over its state and its summary. :func:`run_experiment` does the rest, the same way
for all of them: it opens the run directory (:func:`held_run`), restores the newest checkpoint and every random
stream (:func:`restore_latest`), runs the episodes through the shared loop (:func:`run_episodes`: checkpoints on
a schedule; Ctrl-C or SIGTERM finishes the episode under way, checkpoints and stops) and writes ``summary.json``.

Old run directories are read through one migration (:func:`migrate`): a setting added since a run was written
takes the value that run ran with (``RunKind.earlier``), a retired one is dropped (:data:`RETIRED_SETTINGS`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
from tqdm.auto import tqdm

from grasp_affordance.errors import InputError
from grasp_affordance.runs.checkpoint import (
    DeferredInterrupt,
    capture_rng,
    latest_checkpoint,
    load_checkpoint,
    restore_rng,
    save_checkpoint,
    terminate_as_interrupt,
)
from grasp_affordance.runs.config import config_from_dict, config_to_dict
from grasp_affordance.runs.provenance import record_code_session
from grasp_affordance.runs.rundir import RunDir, differences

RNG_KEY = "rng"
"""Checkpoint key of every random stream's state (``capture_rng``): the experiment's own generators and the
process-wide ones."""

RETIRED_SETTINGS: Mapping[str, tuple[Any, ...]] = {
    "goal_as_channels": (False,),
    "updates": ("inline", "worker"),
}
"""Settings removed from the package (by their last key, in any nested config) with the values a stored run may
hold under which it goes on as the package runs now: :func:`migrate` drops them. A retired key with another
value stays, so loading it fails as any unknown setting does. ``goal_as_channels`` was the encoder's goal-image
option, which left with the learners' goal conditioning; no run ever set it. ``updates`` chose where TD3's
updates ran: ``inline`` is how every run updates now, and a ``worker`` run (its updates in a second process,
the behaviour policy one update older) continues inline from its checkpoint's agent and replay."""


class RunConfig(Protocol):
    """What the engine reads of a run's configuration (a frozen dataclass)."""

    @property
    def episodes(self) -> int:
        """Episodes of the run (the one setting a resumed run may change, upwards)."""
        ...

    @property
    def checkpoint_every(self) -> int:
        """Episodes between checkpoints."""
        ...

    @property
    def keep_checkpoints(self) -> int:
        """Newest checkpoints kept on disk."""
        ...


C = TypeVar("C", bound=RunConfig)


class Experiment(Protocol):
    """One runner as the engine runs it. Subclass it to inherit the do-nothing defaults (``start``,
    ``after_episode``, ``close``); the bodies say ``return None`` so that they are not abstract."""

    def start(self, episode: int) -> None:
        """Called once the run stands restored after ``episode`` episodes (0 for a new run), before the first
        episode runs."""
        return None

    def run_episode(self, n: int) -> Mapping[str, str] | None:
        """Run episode ``n`` to its end, its rows on disk; may return the progress bar's postfix."""
        ...

    def after_episode(self, n: int) -> None:
        """Called once episode ``n`` and its checkpoint (when one was due) are written: hooks, logs."""
        return None

    def generators(self) -> Mapping[str, np.random.Generator]:
        """The experiment's own random streams by name; the engine checkpoints and restores them with the
        process-wide ones (python, numpy, torch)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything else needed to continue exactly (networks, replay, learners, counters)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned (the checkpoint also holds ``episode`` and ``rng``)."""
        ...

    def summary(self) -> dict[str, Any]:
        """The run's headline numbers (``summary.json``)."""
        ...

    def close(self) -> None:
        """Release what the experiment holds (envs, worker processes, progress bars)."""
        return None


class Model(Protocol):
    """The model a :class:`Wrapper` runs: its own random stream and state."""

    rng: np.random.Generator
    """Its random stream (rollouts, starts)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue it exactly."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        ...


class Wrapper(Experiment):
    """An :class:`Experiment` around a model that holds the science (``model``: its state and its stream) while
    the wrapper writes its rows and snapshots; the engine checkpoints the stream under :attr:`stream`."""

    model: Model
    """What the experiment runs."""
    stream: str
    """The checkpoint's name for the model's stream (kept: older checkpoints restore by it)."""

    def generators(self) -> dict[str, np.random.Generator]:
        """The model's stream."""
        return {self.stream: self.model.rng}

    def state_dict(self) -> dict[str, Any]:
        """The model's state."""
        return self.model.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""
        self.model.load_state_dict(state)


def migrate(stored: Mapping[str, Any], earlier: Mapping[str, Any]) -> dict[str, Any]:
    """A stored configuration as the package reads it now: the settings of ``earlier`` it lacks added (nested
    configs included), the :data:`RETIRED_SETTINGS` it holds at a retired value dropped."""
    merged = {
        key: value
        for key, value in stored.items()
        if not (key in RETIRED_SETTINGS and value in RETIRED_SETTINGS[key])
    }
    for key, value in merged.items():
        if isinstance(value, Mapping):
            nested = earlier.get(key)
            merged[key] = migrate(value, nested if isinstance(nested, Mapping) else {})
    for key, value in earlier.items():
        merged.setdefault(key, value)
    return merged


@dataclass(frozen=True)
class RunKind(Generic[C]):
    """A runner's entry in ``config.json``: its name, its configuration class and how older records read."""

    runner: str
    """The ``runner`` name written into ``config.json``."""
    config: type[C]
    """The configuration class stored under ``config``."""
    earlier: Mapping[str, Any] = field(default_factory=dict)
    """Settings whose default changed or that came after runs were written, with the value a record that lacks
    them ran with (a nested dict holds a nested config's). A setting absent from the record and from here takes
    its default: the package did what the default does when the run was written."""

    def stored(self, run: RunDir | str | os.PathLike[str]) -> C:
        """The configuration of the run at ``run``, migrated (:func:`migrate`); another runner's run, or a
        record that does not load, is an ``InputError``."""
        opened = run if isinstance(run, RunDir) else RunDir.open(run)
        if opened.runner != self.runner:
            raise InputError(f"{str(opened.path)!r} holds a {opened.runner!r} run, not a {self.runner!r} one")
        return config_from_dict(self.config, migrate(opened.config(), self.earlier))

    def resumed(
        self, out: str | os.PathLike[str], given: Callable[[], C] | None = None, episodes: int | None = None
    ) -> C:
        """The configuration a command's ``--resume`` continues: the stored one, with ``episodes`` if given.

        A missing run is an error (a fresh run starts without ``--resume``). ``given`` builds the configuration
        the command line describes when it spelled out run settings: they must be the stored ones.
        """
        stored = self.stored(out)
        if given is not None:
            changed = _changed(stored, given())
            if changed:
                raise InputError(
                    "--resume continues the run with its stored settings; leave out the options that differ "
                    f"({', '.join(changed)})"
                )
        return stored if episodes is None else dataclasses.replace(stored, episodes=episodes)  # type: ignore[type-var]


def _changed(stored: RunConfig, given: RunConfig) -> list[str]:
    """The dotted settings in which ``given`` departs from ``stored``, besides ``episodes``."""
    return differences(config_to_dict(stored), config_to_dict(given), ignore=("episodes",))


@contextlib.contextmanager
def held_run(kind: RunKind[C], config: C, out: str | os.PathLike[str], resume: bool) -> Iterator[RunDir]:
    """The run directory at ``out`` for ``config``, held by this process (``RunDir.lock``) while the block runs.

    A new run's directory is created. With ``resume`` the run there is held before anything in it changes (a
    second process is refused), its stored settings must be ``config``'s except ``episodes``, which may not fall
    below its last checkpoint, and ``config.json`` is rewritten when it holds other values than ``config`` (the
    new episode budget, or a record migrated from an earlier version); ``summary.json`` goes, as the run goes on.
    """
    if not resume:
        run = RunDir.create(out, kind.runner, config_to_dict(config))
        with run.lock():
            yield run
        return
    run = RunDir.open(out)
    with run.lock():
        changed = _changed(kind.stored(run), config)
        if changed:
            raise InputError(
                f"cannot resume with other settings than the run's (only episodes may change): {changed}"
            )
        latest = latest_checkpoint(run.checkpoints)
        if latest is not None and config.episodes < latest[0]:
            raise InputError(
                f"the run has done {latest[0]} episodes (its last checkpoint); episodes must be at least that, "
                f"got {config.episodes}"
            )
        record = config_to_dict(config)
        if run.config() != record:
            run.write_config(kind.runner, record)
        run.clear_summary()
        yield run


def restore_latest(experiment: Experiment, run: RunDir) -> int:
    """Restore ``experiment`` and every random stream from the run's newest checkpoint; returns the episodes it
    holds (0 when there is none)."""
    latest = latest_checkpoint(run.checkpoints)
    if latest is None:
        return 0
    state = load_checkpoint(latest[1])
    experiment.load_state_dict(state)
    # Last, so that nothing restoring the state draws from a stream after it is put back.
    restore_rng(state[RNG_KEY], experiment.generators())
    return latest[0]


def _save(experiment: Experiment, run: RunDir, episode: int, keep: int) -> Path:
    """Checkpoint ``experiment`` and every random stream after ``episode`` episodes; keep the newest ``keep``."""
    state = {**experiment.state_dict(), RNG_KEY: capture_rng(experiment.generators())}
    return save_checkpoint(run.checkpoints, episode, state, keep)


def run_episodes(
    done: int,
    total: int,
    episode: Callable[[int], Mapping[str, str] | None],
    save: Callable[[int], object],
    checkpoint_every: int,
    progress: bool = False,
    after: Callable[[int], object] | None = None,
) -> int:
    """Run episodes ``done + 1 .. total`` (``episode(n)`` runs one to its end, its rows on disk, and may return
    the progress bar's postfix; ``save(n)`` checkpoints it); returns the last episode finished (``total`` unless
    interrupted, in which case ``KeyboardInterrupt`` propagates).

    A checkpoint follows every ``checkpoint_every``-th episode and the last. On the first interrupt the
    episode under way finishes, a checkpoint of it is written (unless one exists already) and
    ``KeyboardInterrupt`` is raised; a second interrupt stops at once, and then the newest checkpoint is the
    last complete one. ``after(n)`` runs once episode ``n`` and its checkpoint are done (hooks, logs); an
    interrupt raised there is taken between episodes.
    """
    if checkpoint_every < 1:
        raise InputError(f"checkpoint_every must be >= 1, got {checkpoint_every}")
    last_saved = finished = done
    # An interrupt inside an episode leaves the state mid-episode: nothing may be saved from it.
    between_episodes = True
    bar = tqdm(total=total, initial=done, unit="ep", disable=not progress, dynamic_ncols=True)
    try:
        with DeferredInterrupt("finishing this episode, then a checkpoint") as interrupt:
            for n in range(done + 1, total + 1):
                if interrupt.requested:
                    raise KeyboardInterrupt
                between_episodes = False
                postfix = episode(n)
                finished, between_episodes = n, True
                if n % checkpoint_every == 0 or n == total:
                    save(n)
                    last_saved = n
                if after is not None:
                    after(n)
                if postfix:
                    bar.set_postfix(postfix, refresh=False)
                bar.update(1)
    except KeyboardInterrupt:
        if between_episodes and finished != last_saved:
            save(finished)
        raise
    finally:
        bar.close()
    return finished


@dataclass(frozen=True)
class RunResult:
    """What :func:`run_experiment` returns."""

    run: RunDir
    """The run directory."""
    summary: dict[str, Any]
    """The summary written to ``summary.json``."""


def run_experiment(
    kind: RunKind[C],
    config: C,
    out: str | os.PathLike[str],
    resume: bool,
    build: Callable[[RunDir], Experiment],
    progress: bool = False,
) -> RunResult:
    """Run ``config``'s episodes into ``out`` (a new run, or with ``resume`` the one there, continued from its
    newest checkpoint, the table rows written after it dropped); ``build(run)`` makes the experiment once the run
    directory is held. Returns the summary, also written to ``summary.json``. Ctrl-C or SIGTERM finishes the
    episode under way, checkpoints it and raises ``KeyboardInterrupt``; while the run starts, they stop it at once
    (``terminate_as_interrupt``). A new run that stops before it finished its first episode (a failure, or a stop
    while it starts) removes what it wrote, so that the same command starts it again.
    """
    out = Path(out)
    made = [] if resume else [folder for folder in (out, *out.parents) if not folder.exists()]
    finished = 0
    run: RunDir | None = None
    with contextlib.ExitStack() as held:
        held.enter_context(terminate_as_interrupt())
        try:
            run = held.enter_context(held_run(kind, config, out, resume))
            experiment = build(run)
            try:
                done = restore_latest(experiment, run)
                run.metrics.truncate(done)
                run.evals.truncate(done)
                experiment.start(done)
                # After ``start``, which may still refuse the run (a manipulation run on another environment); a
                # session that trains no episode (a finished run opened again) is no part of the run's record.
                if done < config.episodes:
                    record_code_session(run, done)

                def episode(n: int) -> Mapping[str, str] | None:
                    nonlocal finished
                    postfix = experiment.run_episode(n)
                    finished = n
                    return postfix

                run_episodes(
                    done,
                    config.episodes,
                    episode,
                    lambda n: _save(experiment, run, n, config.keep_checkpoints),
                    config.checkpoint_every,
                    progress=progress,
                    after=experiment.after_episode,
                )
                summary = experiment.summary()
                run.write_summary(summary)
            finally:
                experiment.close()
        except BaseException:
            # ``run`` is set once this process made the run directory (a refused start made nothing).
            if run is not None and not resume and finished == 0:
                run.discard(made)
            raise
    return RunResult(run, summary)


__all__ = [
    "RETIRED_SETTINGS",
    "RNG_KEY",
    "Experiment",
    "Model",
    "RunConfig",
    "RunKind",
    "RunResult",
    "Wrapper",
    "held_run",
    "migrate",
    "restore_latest",
    "run_episodes",
    "run_experiment",
]
