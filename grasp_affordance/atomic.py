"""Write files so that a crash or Ctrl-C never leaves a half-written result behind."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from grasp_affordance.errors import InputError

TEMP_MARK = ".tmp"
"""Part of every temporary name :func:`atomic_path` makes (``.<name>.<random>.tmp<suffix>``)."""


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds.

    The temporary file keeps ``path``'s suffix so that writers which pick a format from the suffix
    (``np.savez`` adds ``.npz`` when it is missing) write exactly the file we rename.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f"{TEMP_MARK}{target.suffix}", dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates 0600 files; give the result the mode an ordinary open() would have.
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def check_writable(path: str | os.PathLike[str]) -> None:
    """Raise ``InputError`` now, before any work, when a file cannot be written at ``path`` later.

    Creates and removes a temporary file beside ``path`` (and the missing parent folders it needs, which are
    removed again); an existing ``path`` is left untouched, and nothing is left behind.
    """
    target = Path(path)
    if target.is_dir():
        raise InputError(f"cannot write {str(target)!r}: it is a directory")
    missing = [d for d in (target.parent, *target.parent.parents) if not d.exists()]
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=target.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    finally:
        for folder in missing:  # deepest first
            with contextlib.suppress(OSError):
                folder.rmdir()


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete what :func:`atomic_path` left in ``folder`` (not below it) when its process was killed (a
    ``kill -9`` mid-write leaves a temporary as large as the file, a replay buffer's size for a checkpoint).

    Only for a folder no other process writes into at the moment, e.g. a run directory under its lock.
    Returns the paths removed.
    """
    base = Path(folder)
    if not base.is_dir():
        return []
    stale = [p for p in base.iterdir() if p.is_file() and p.name.startswith(".") and TEMP_MARK in p.name]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


__all__ = ["TEMP_MARK", "atomic_path", "check_writable", "remove_stale_temporaries", "write_text_atomic"]
