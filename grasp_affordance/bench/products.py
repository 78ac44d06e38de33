"""A step's matrix products replayed alone, at the shapes and memory layouts the step ran them.

A floor counted from the networks' shapes assumes every product runs at the large-product rate; a learner's
small products do not. Replaying exactly the products one step called (the same operators on fresh tensors of
the same shapes, strides and dtypes, nothing else) measures what those products cost on this machine, so a
step's time splits into its products and everything around them: what a faster implementation of the rest could
still win, and what only faster products could.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_map

from grasp_affordance.bench.td3 import work_rate

aten = torch.ops.aten

PRODUCT_OPS = frozenset(
    {
        aten.mm.default,
        aten.mm.out,
        aten.addmm.default,
        aten.addmm.out,
        aten.bmm.default,
        aten.bmm.out,
        aten.baddbmm.default,
        aten.convolution.default,
        aten.convolution_backward.default,
    }
)
"""The operators replayed: matrix products and convolutions, forward and backward, as CPU kernels see them
(``nn.Linear`` and ``torch.matmul`` reach these after autograd's decomposition)."""


@dataclass(frozen=True)
class TensorSpec:
    """What a replayed call's tensor argument looks like."""

    shape: tuple[int, ...]
    """Its sizes."""
    stride: tuple[int, ...]
    """Its strides (a transposed operand stays transposed)."""
    dtype: torch.dtype
    """Its element type."""

    def make(self, generator: torch.Generator) -> torch.Tensor:
        """A fresh tensor of this layout, filled with standard normal values (through its storage: a broadcast
        operand's zero strides make elements share memory)."""
        size = (
            1 + sum((n - 1) * st for n, st in zip(self.shape, self.stride, strict=True))
            if all(self.shape)
            else 0
        )
        storage = torch.empty(size, dtype=self.dtype)
        if storage.is_floating_point():
            storage.normal_(generator=generator)
        return storage.as_strided(self.shape, self.stride)


@dataclass(frozen=True)
class ProductCall:
    """One product a step called: the operator and its arguments, tensors as :class:`TensorSpec`."""

    op: Any
    """The aten operator overload."""
    args: tuple[Any, ...]
    """Positional arguments."""
    kwargs: dict[str, Any]
    """Keyword arguments (``out=`` among them)."""


def _spec(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return TensorSpec(tuple(value.shape), tuple(value.stride()), value.dtype)
    return value


class _Recorder(TorchDispatchMode):
    def __init__(self) -> None:
        super().__init__()
        self.calls: list[ProductCall] = []

    def __torch_dispatch__(
        self, func: Any, types: Any, args: tuple[Any, ...] = (), kwargs: dict[str, Any] | None = None
    ) -> Any:
        kwargs = kwargs or {}
        if func in PRODUCT_OPS:
            self.calls.append(ProductCall(func, tree_map(_spec, args), tree_map(_spec, kwargs)))
        return func(*args, **kwargs)


def record_products(work: Callable[[], object]) -> list[ProductCall]:
    """The products one call of ``work`` runs, in order (``work`` runs once, for real)."""
    recorder = _Recorder()
    with recorder:
        work()
    return recorder.calls


def replay_rate(calls: list[ProductCall], seconds: float, seed: int = 0) -> float:
    """Replays per second of ``calls`` (every one, in order, on tensors made once), timed for ``seconds``."""
    generator = torch.Generator().manual_seed(seed)

    def made(value: Any) -> Any:
        return value.make(generator) if isinstance(value, TensorSpec) else value

    ready = [(c.op, tree_map(made, c.args), tree_map(made, c.kwargs)) for c in calls]

    def replay() -> int:
        with torch.no_grad():
            for op, args, kwargs in ready:
                op(*args, **kwargs)
        return 1

    return work_rate(replay, seconds)


def products_rate(work: Callable[[], int], seconds: float) -> float:
    """Units of ``work`` per second (``work`` returns how many it did) if it ran only its products: one call's
    products recorded, then replayed for ``seconds``."""
    units = 0

    def counted() -> None:
        nonlocal units
        units = work()

    calls = record_products(counted)
    return units * replay_rate(calls, seconds)


__all__ = ["PRODUCT_OPS", "ProductCall", "TensorSpec", "products_rate", "record_products", "replay_rate"]
