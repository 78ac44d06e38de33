"""Input paths checked once, with one message for every loader."""

from __future__ import annotations

import os
import zipfile
import zlib
from pathlib import Path

from grasp_affordance.errors import InputError

NPZ_READ_ERRORS: tuple[type[Exception], ...] = (
    zipfile.BadZipFile,
    zlib.error,
    OSError,
    ValueError,
    EOFError,
    KeyError,
    TypeError,
)
"""What reading a damaged ``.npz`` raises (truncation, bit flips, bad headers, missing members, a member of the
wrong kind converted to a scalar); a loader turns these into one ``InputError``."""


def existing_file(path: str | os.PathLike[str], kind: str) -> Path:
    """``path`` as a ``Path`` if it names a file; ``InputError`` saying what is there otherwise.

    ``kind`` names the file in the message (``"mesh file"``, ``"candidate file"``, ...).
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{kind} {str(p)!r} is a directory; give the file itself")
    if not p.is_file():
        raise InputError(f"{kind} {str(p)!r} does not exist")
    return p


__all__ = ["NPZ_READ_ERRORS", "existing_file"]
