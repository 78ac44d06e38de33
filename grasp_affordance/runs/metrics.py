"""``MetricsTable``: a CSV file of per-episode (or per-evaluation) rows that survives a crash.

Rows are appended, flushed and fsynced, so after a crash the file holds every row written before it, plus at
most one torn last line, which the reader drops. Columns are taken from the rows: a row with a key the header
lacks (a learner that starts reporting a new loss) rewrites the file atomically with the wider header, and
missing values are stored empty and read back as NaN. Every runner writes its tables through this class, so
plots and resume read them in one way.

A file damaged by hand or by the disk is read as far as it can be: a row whose index cell is not a number, or
whose number of cells does not match the header, is skipped, and a cell that does not parse in a numeric
column reads as NaN; ``skipped`` says how many rows and cells were passed over.
"""

from __future__ import annotations

import csv
import io
import math
import os
import resource
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from grasp_affordance.atomic import write_text_atomic
from grasp_affordance.errors import InputError

Value = int | float | str | bool
"""What a metrics cell may hold; booleans are written as 0/1."""


def _cell(value: Value | None) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


class MetricsTable:
    """One CSV file of rows with named columns; the first column names the step the row belongs to."""

    def __init__(self, path: str | os.PathLike[str], index: str = "episode") -> None:
        self.path = Path(path)
        """Where the CSV lives."""
        self.index = index
        """The column that orders rows (an episode or evaluation counter); used by ``truncate``."""
        self._columns: list[str] | None = None
        self.skipped = 0
        """Rows and cells the last read passed over because they were damaged."""

    @property
    def columns(self) -> list[str]:
        """Column names in file order (empty for a table not written yet)."""
        if self._columns is None:
            self._columns = self._read_header()
        return list(self._columns)

    def append(self, rows: Sequence[Mapping[str, Value | None]]) -> None:
        """Append ``rows`` and fsync; widen the header first if a row brings new keys."""
        if not rows:
            return
        for row in rows:
            if self.index not in row:
                raise InputError(f"a row of {self.path.name} lacks its index column {self.index!r}")
        columns = self.columns or [self.index]
        new = [k for row in rows for k in row if k not in columns]
        if new:
            columns = columns + list(dict.fromkeys(new))
            self._rewrite(columns, self.read_rows())
        with self.path.open("a", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            for row in rows:
                writer.writerow([_cell(row.get(c)) for c in columns])
            f.flush()
            os.fsync(f.fileno())

    def replace(self, rows: Sequence[Mapping[str, Value | None]]) -> None:
        """Replace the whole table with ``rows`` atomically (columns in first-seen key order)."""
        columns = list(dict.fromkeys(k for row in rows for k in row)) or [self.index]
        self._rewrite(columns, [{c: _cell(row.get(c)) for c in columns} for row in rows])

    def read_rows(self) -> list[dict[str, str]]:
        """Every complete, well-formed row as strings (a torn last line from a crash is dropped, and so is a row
        whose index is not a number or whose cells do not match the header: see ``skipped``)."""
        self.skipped = 0
        if not self.path.exists():
            return []
        try:
            text = self.path.read_text()
            lines = list(csv.reader(io.StringIO(text)))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise InputError(f"{str(self.path)!r} is not a readable CSV table ({exc})") from None
        if not lines:
            return []
        header, body = lines[0], lines[1:]
        if body and not text.endswith("\n"):
            body = body[:-1]
        rows = [dict(zip(header, line, strict=True)) for line in body if len(line) == len(header)]
        good = [r for r in rows if _finite(_number(r.get(self.index, "")))]
        self.skipped = len(body) - len(good)
        return good

    def read_columns(self) -> dict[str, NDArray[np.float64]]:
        """Numeric columns as float arrays (empty cells are NaN); text columns are left out.

        A column is numeric when most of its filled cells are numbers; its other cells read as NaN.
        """
        rows = self.read_rows()
        skipped = self.skipped
        out: dict[str, NDArray[np.float64]] = {}
        for c in self.columns:
            cells = [r[c] for r in rows]
            values = [_number(v) if v != "" else math.nan for v in cells]
            bad = sum(v is None for v in values)
            if bad * 2 > sum(v != "" for v in cells):
                continue
            out[c] = np.array([math.nan if v is None else v for v in values], dtype=np.float64)
            skipped += bad
        self.skipped = skipped
        return out

    def truncate(self, last_index: int) -> None:
        """Drop rows whose index is above ``last_index`` (rows written after the checkpoint we resume from), and
        any damaged ones."""
        rows = self.read_rows()
        kept = [r for r in rows if float(r[self.index]) <= last_index]
        torn = self.path.exists() and not self.path.read_text().endswith("\n")
        if self.skipped or len(kept) != len(rows) or torn:
            self._rewrite(self.columns, kept)

    def _read_header(self) -> list[str]:
        if not self.path.exists():
            return []
        with self.path.open(newline="") as f:
            return next(csv.reader(f), [])

    def _rewrite(self, columns: list[str], rows: Sequence[Mapping[str, str]]) -> None:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([row.get(c, "") for c in columns])
        write_text_atomic(self.path, buf.getvalue())
        self._columns = columns


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) or math.isnan(value) else None


def _finite(value: float | None) -> bool:
    return value is not None and math.isfinite(value)


def format_table(rows: Sequence[Mapping[str, Value | None]], columns: Sequence[str] | None = None) -> str:
    """Rows as an aligned plain-text table (floats to 3 decimals, missing cells as ``-``)."""
    cols = list(columns) if columns is not None else list(dict.fromkeys(k for r in rows for k in r))

    def text(v: Value | None) -> str:
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return "-"
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    cells = [[text(r.get(c)) for c in cols] for r in rows]
    widths = [max([len(c), *(len(line[i]) for line in cells)]) for i, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(v.rjust(w) for v, w in zip(line, widths, strict=True)) for line in cells]
    return "\n".join(lines)


def max_rss_gib() -> float:
    """Peak resident memory of this process so far [GiB] (Linux reports ``ru_maxrss`` in KiB): the hrl runners'
    ``max_rss_gib`` column."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / float(1 << 20)


__all__ = ["MetricsTable", "Value", "format_table", "max_rss_gib"]
