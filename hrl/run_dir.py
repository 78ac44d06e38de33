"""Opening an hrl run directory, new or resumed, the same way for every hrl runner (accuracy, DSC)."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import resource
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, Protocol, TypeVar

from grasp_affordance.errors import InputError
from grasp_affordance.runs.checkpoint import latest_checkpoint
from grasp_affordance.runs.config import config_from_dict, config_to_dict
from grasp_affordance.runs.rundir import RunDir


class EpisodicConfig(Protocol):
    """A run config with an episode budget (the one setting a resumed run may change)."""

    @property
    def episodes(self) -> int: ...


C = TypeVar("C", bound=EpisodicConfig)


def max_rss_gib() -> float:
    """Peak resident memory of this process so far [GiB] (Linux reports ``ru_maxrss`` in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / float(1 << 20)


_ADDED_SINCE: dict[str, Any] = {
    "frame_replay": False,
    "refit": "execution",
    "antmaze": {"robot": "gymnasium"},
}
"""Settings added after runs were written, with the value those runs used where it is not the new default
(accuracy runs before frame replay stored their image rows whole, and their checkpoints hold them so; DSC runs
before the per-episode refit refitted the executed option after each execution, on gymnasium's ant). A nested
dict holds settings of a nested config."""


def load_run_config(run: RunDir, runner: str, cls: type[C]) -> C:
    """The config a run directory written by ``runner`` holds."""
    if run.runner != runner:
        raise InputError(f"{str(run.path)!r} was written by runner {run.runner!r}, not {runner!r}")
    return config_from_dict(cls, _with_missing(run.config(), _added_since(cls)))


def _with_missing(stored: Mapping[str, Any], added: Mapping[str, Any]) -> dict[str, Any]:
    """``stored`` with the settings of ``added`` it lacks, nested configs included."""
    merged = dict(stored)
    for key, value in added.items():
        if key not in merged:
            merged[key] = value
        elif isinstance(value, Mapping) and isinstance(merged[key], Mapping):
            merged[key] = _with_missing(merged[key], value)
    return merged


def _added_since(cls: type[Any]) -> dict[str, Any]:
    """The settings of :data:`_ADDED_SINCE` that ``cls`` has."""
    fields = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in _ADDED_SINCE.items() if k in fields}


def resumed_config(
    out: str | os.PathLike[str],
    runner: str,
    cls: type[C],
    given: Callable[[], C] | None,
    episodes: int | None,
) -> C:
    """The configuration ``--resume`` continues: the one stored at ``out``, with ``episodes`` if given.

    A missing run is an error (a fresh run starts without ``--resume``). ``given`` builds the configuration the
    command line describes when it spelled out run settings (``None`` when it did not): they must be the
    stored ones.
    """
    run = RunDir.open(out)
    stored = load_run_config(run, runner, cls)
    if given is not None:
        diff = run.differences(config_to_dict(given()), ignore=("episodes",), defaults=_added_since(cls))
        if diff:
            raise InputError(
                "--resume continues the run with its stored settings; leave out the options that differ "
                f"({', '.join(diff)})"
            )
    return stored if episodes is None else dataclasses.replace(stored, episodes=episodes)  # type: ignore[type-var]


def episode_file(run: RunDir, folder: str, episode: int) -> Path:
    """Where the per-episode file of ``episode`` in the run's sub-folder ``folder`` lives."""
    return run.cache(folder) / f"ep_{episode:07d}.npz"


def episode_files(run: RunDir, folder: str) -> list[tuple[int, Path]]:
    """``(episode, path)`` of every per-episode file in the run's sub-folder ``folder``, oldest first."""
    directory = run.cache(folder)
    if not directory.is_dir():
        return []
    return sorted((int(p.stem.split("_")[1]), p) for p in directory.glob("ep_*.npz"))


def _open(cfg: Any, out: Path, resume: bool, runner: str) -> RunDir:
    if not (resume and (out / "config.json").is_file()):
        return RunDir.create(out, runner, config_to_dict(cfg))
    run = RunDir.open(out)
    stored = load_run_config(run, runner, type(cfg))
    diff = run.differences(config_to_dict(cfg), ignore=("episodes",), defaults=_added_since(type(cfg)))
    if diff:
        raise InputError(f"--resume with settings that differ from the stored run: {', '.join(diff)}")
    latest = latest_checkpoint(run.checkpoints)
    if latest is not None and cfg.episodes < latest[0]:
        raise InputError(
            f"the run has done {latest[0]} episodes (its last checkpoint); episodes must be at least that, "
            f"got {cfg.episodes}"
        )
    if cfg.episodes != stored.episodes:
        run.write_config(runner, config_to_dict(cfg))
    return run


@contextlib.contextmanager
def held_run(cfg: EpisodicConfig, out: Path, resume: bool, runner: str) -> Iterator[RunDir]:
    """The run directory at ``out``, created (or with ``resume`` and a stored config, reopened after checking
    that its settings match ``cfg`` except ``episodes``), held by :meth:`RunDir.lock` before anything in it
    changes, so that a second process is refused."""
    with contextlib.ExitStack() as held:
        existing = resume and (out / "config.json").is_file()
        if existing:
            held.enter_context(RunDir.open(out).lock())
        run = _open(cfg, out, resume, runner)
        if not existing:
            held.enter_context(run.lock())
        yield run


__all__ = [
    "EpisodicConfig",
    "episode_file",
    "episode_files",
    "held_run",
    "load_run_config",
    "max_rss_gib",
    "resumed_config",
]
