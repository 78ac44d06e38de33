"""``RunDir``: the one on-disk shape every runner (manipulation, accuracy, DSC) writes.

::

    RUN/config.json       {"format_version", "runner", "config": {...}, "provenance": {...}}: the full
                          configuration, and the environment, inputs and code versions it ran on
    RUN/metrics.csv       one row per training episode
    RUN/eval.csv          one row per evaluation
    RUN/checkpoints/      the latest checkpoint(s), see ``checkpoint.py``
    RUN/summary.json      written last: its presence means the run finished
    RUN/<cache files>     anything a runner computes once per run (start observations, ...)

Sweeps, plots, ``eval`` and ``--resume`` only rely on this layout, never on which runner wrote it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from grasp_affordance.atomic import TEMP_MARK, remove_stale_temporaries, write_text_atomic
from grasp_affordance.errors import InputError
from grasp_affordance.runs.metrics import MetricsTable

FORMAT_VERSION = 1
"""Bumped when a file of the run directory changes meaning."""

CONFIG_FILE = "config.json"
METRICS_FILE = "metrics.csv"
EVAL_FILE = "eval.csv"
SUMMARY_FILE = "summary.json"
CHECKPOINT_DIR = "checkpoints"
PROVENANCE_KEY = "provenance"
"""Key of ``config.json``'s record of what the run ran on besides its settings (``runs.provenance``)."""
LOCK_FILE = ".lock"
"""Held (``flock``) by the process that trains the run; holds its pid."""


def _dump(obj: Mapping[str, Any]) -> str:
    return json.dumps(obj, indent=2, sort_keys=True, allow_nan=True) + "\n"


def _load_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{str(path)!r} is not readable JSON ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{str(path)!r} must hold a JSON object")
    return data


def flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested config dicts as one level with dotted keys (``td3.batch_size``), for grouping and diffs."""
    flat: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, prefix=f"{name}."))
        else:
            flat[name] = value
    return flat


def differences(a: Mapping[str, Any], b: Mapping[str, Any], ignore: Iterable[str] = ()) -> list[str]:
    """The dotted keys (sorted) whose values differ between two nested config dicts, except ``ignore``; a key
    one of them lacks differs."""
    flat_a, flat_b = flatten(a), flatten(b)
    keys = sorted((set(flat_a) | set(flat_b)) - set(ignore))
    return [k for k in keys if flat_a.get(k) != flat_b.get(k)]


@dataclass(frozen=True)
class RunDir:
    """A run directory on disk (it may not exist yet)."""

    path: Path
    """The directory itself."""

    @classmethod
    def create(cls, path: str | os.PathLike[str], runner: str, config: Mapping[str, Any]) -> RunDir:
        """Start a new run at ``path``: a new folder, or an existing one holding nothing but what a start
        stopped before it wrote its config leaves (its lock file, a temporary, an empty checkpoint folder).
        Refuse an existing run, and a folder of anything else: the run would land among someone's files."""
        run = cls(Path(path))
        run.check_new()
        run.path.mkdir(parents=True, exist_ok=True)
        run.checkpoints.mkdir(exist_ok=True)
        run.write_config(runner, config)
        return run

    def check_new(self) -> None:
        """``InputError`` unless :meth:`create` may start a run here (a runner checks it before slow work)."""
        if self.config_path.exists():
            raise InputError(
                f"{str(self.path)!r} already holds a run; pass --resume to continue it or choose another --out"
            )
        if self.path.is_dir():
            foreign = sorted(entry.name for entry in self.path.iterdir() if not _start_leftover(entry))
            if foreign:
                shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
                raise InputError(
                    f"{str(self.path)!r} is not empty and holds no run ({shown}); choose an empty folder or "
                    "another --out"
                )

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> RunDir:
        """An existing run; ``InputError`` when ``path`` holds none."""
        run = cls(Path(path))
        if not run.exists:
            raise InputError(f"{str(run.path)!r} is not a run directory (it has no {CONFIG_FILE})")
        return run

    @property
    def exists(self) -> bool:
        """True once ``config.json`` is written: there is a run here to resume."""
        return self.config_path.is_file()

    @property
    def config_path(self) -> Path:
        """``config.json``."""
        return self.path / CONFIG_FILE

    @property
    def summary_path(self) -> Path:
        """``summary.json``."""
        return self.path / SUMMARY_FILE

    @property
    def checkpoints(self) -> Path:
        """The checkpoint folder."""
        return self.path / CHECKPOINT_DIR

    @property
    def metrics(self) -> MetricsTable:
        """Per-episode training rows."""
        return MetricsTable(self.path / METRICS_FILE, index="episode")

    @property
    def evals(self) -> MetricsTable:
        """Per-evaluation rows, indexed by the training episode they were taken after."""
        return MetricsTable(self.path / EVAL_FILE, index="episode")

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the run for this process while the block runs; another process already holding it makes this
        an ``InputError`` (two writers would interleave their rows and checkpoints)."""
        handle = (self.path / LOCK_FILE).open("a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip()
            handle.close()
            who = f" (pid {holder})" if holder else ""
            raise InputError(
                f"run {str(self.path)!r} is in use by another process{who}; wait for it or choose another --out"
            ) from None
        try:
            handle.truncate(0)
            handle.write(f"{os.getpid()}\n")
            handle.flush()
            # Held alone now, so whatever temporaries are here belong to a writer that was killed.
            for folder in (self.path, self.checkpoints):
                remove_stale_temporaries(folder)
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()

    def episode_file(self, folder: str, episode: int) -> Path:
        """Where the per-episode file of ``episode`` in the run's sub-folder ``folder`` lives."""
        return self.path / folder / f"ep_{episode:07d}.npz"

    def episode_files(self, folder: str) -> list[tuple[int, Path]]:
        """``(episode, path)`` of every per-episode file in the run's sub-folder ``folder``, oldest first."""
        return sorted((int(p.stem.split("_")[1]), p) for p in (self.path / folder).glob("ep_*.npz"))

    def write_config(self, runner: str, config: Mapping[str, Any]) -> None:
        """Write ``config.json`` atomically (a ``provenance`` block already there stays)."""
        record: dict[str, Any] = {"format_version": FORMAT_VERSION, "runner": runner, "config": config}
        if self.config_path.is_file():
            kept = _load_json(self.config_path).get(PROVENANCE_KEY)
            if kept is not None:
                record[PROVENANCE_KEY] = kept
        write_text_atomic(self.config_path, _dump(record))

    def provenance(self) -> dict[str, Any]:
        """The ``provenance`` block of ``config.json`` (empty for a run written before it existed)."""
        kept = self._record().get(PROVENANCE_KEY)
        return dict(kept) if isinstance(kept, Mapping) else {}

    def write_provenance(self, provenance: Mapping[str, Any]) -> None:
        """Replace the ``provenance`` block of ``config.json`` (atomically; the settings stay as they are)."""
        record = self._record()
        record[PROVENANCE_KEY] = dict(provenance)
        write_text_atomic(self.config_path, _dump(record))

    def _record(self) -> dict[str, Any]:
        record = _load_json(self.config_path)
        if record.get("format_version") != FORMAT_VERSION or not isinstance(record.get("config"), dict):
            raise InputError(
                f"{str(self.config_path)!r} is not a run config of format {FORMAT_VERSION} "
                "(expected keys format_version, runner, config)"
            )
        return record

    @property
    def runner(self) -> str:
        """Which runner wrote the run (``"manipulation"``, ...)."""
        return str(self._record().get("runner", ""))

    def config(self) -> dict[str, Any]:
        """The stored configuration as a (nested) dict, as written (``runs.engine.RunKind.stored`` reads it as
        the package does now)."""
        return dict(self._record()["config"])

    @property
    def finished(self) -> bool:
        """True once ``summary.json`` exists."""
        return self.summary_path.is_file()

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """Write ``summary.json`` atomically (this marks the run finished)."""
        write_text_atomic(self.summary_path, _dump(summary))

    def read_summary(self) -> dict[str, Any]:
        """The summary of a finished run."""
        if not self.finished:
            raise InputError(f"run {str(self.path)!r} has not finished (no {SUMMARY_FILE})")
        return _load_json(self.summary_path)

    def clear_summary(self) -> None:
        """Mark the run unfinished again (it is being continued)."""
        self.summary_path.unlink(missing_ok=True)

    def discard(self, made: Iterable[Path] = ()) -> None:
        """Delete everything in the run directory, then each folder of ``made`` (deepest first: the run
        directory and the parents created for it) that is empty by then. For a new run stopped before it
        finished an episode: that is no run, and the same command must start it afresh."""
        if self.path.is_dir():
            for entry in self.path.iterdir():
                if entry.is_dir() and not entry.is_symlink():
                    shutil.rmtree(entry)
                else:
                    entry.unlink(missing_ok=True)
        for folder in made:
            with contextlib.suppress(OSError):
                folder.rmdir()


def _start_leftover(entry: Path) -> bool:
    """``entry`` of a folder without ``config.json`` is what a run's start leaves when it is killed before
    writing its config: the lock file, an atomic write's temporary, or the empty checkpoint folder."""
    if entry.name == CHECKPOINT_DIR:
        return entry.is_dir() and not any(entry.iterdir())
    return entry.name == LOCK_FILE or (entry.name.startswith(".") and TEMP_MARK in entry.name)


def find_runs(paths: Iterable[str | os.PathLike[str]]) -> list[RunDir]:
    """Every run directory at or below ``paths`` (a sweep folder expands to its runs), sorted by path."""
    found: set[Path] = set()
    for p in map(Path, paths):
        if (p / CONFIG_FILE).is_file():
            found.add(p)
        elif p.is_dir():
            found.update(c.parent for c in p.rglob(CONFIG_FILE))
        else:
            raise InputError(f"{str(p)!r} is neither a run directory nor a folder of runs")
    return [RunDir(p) for p in sorted(found)]


__all__ = [
    "CHECKPOINT_DIR",
    "CONFIG_FILE",
    "EVAL_FILE",
    "FORMAT_VERSION",
    "METRICS_FILE",
    "PROVENANCE_KEY",
    "SUMMARY_FILE",
    "RunDir",
    "differences",
    "find_runs",
    "flatten",
]
