"""Speed benchmarks of the pipeline stages; each module returns a typed result with a ``format()`` method."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any, ClassVar, TypeVar

T = TypeVar("T")


class BenchResult:
    """Base of the benchmarks' frozen result dataclasses."""

    __dataclass_fields__: ClassVar[dict[str, Any]]  # each subclass is a dataclass: asdict takes it
    DERIVED: ClassVar[tuple[str, ...]] = ()
    """The properties :meth:`as_dict` adds to the fields."""

    def as_dict(self) -> dict[str, Any]:
        """The record as a plain dict (for JSON): its fields, then its ``DERIVED`` properties."""
        return {**asdict(self), **{name: getattr(self, name) for name in self.DERIVED}}


def timed(work: Callable[[], T]) -> tuple[T, float]:
    """What ``work()`` returns, and the wall time [s] it took."""
    start = time.perf_counter()
    result = work()
    return result, time.perf_counter() - start
