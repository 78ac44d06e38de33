"""Network building blocks shared by TD3, the IVF and the classifiers: encoders, MLPs, stacked critics.

Every network reads observations through an :class:`Encoder`, which turns ``(B, *obs_shape)`` into flat
features ``(B, out_dim)`` (a goal-conditioned skill stacks its goal into the observation). Vectors are flattened,
symbolic states may go through an MLP, ``84×84`` images through a Nature-DQN CNN.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from torch import Tensor, nn

from grasp_affordance.errors import InputError

EncoderKind = Literal["flatten", "mlp", "cnn"]
ENCODER_KINDS: tuple[EncoderKind, ...] = ("flatten", "mlp", "cnn")


LAYER_NORM_EPS = 1e-5
"""ε of the hidden layers' layer normalisation (torch's default)."""


def set_torch_threads(n_threads: int) -> None:
    """Set torch's intra-op thread count; runners call this once (small networks run best on 1-2 threads)."""
    if n_threads < 1:
        raise InputError(f"n_threads must be >= 1, got {n_threads}")
    torch.set_num_threads(n_threads)


def free_cores() -> int:
    """The cores this process may run on less those other work keeps busy (the 1-minute load average, rounded),
    at least 1. Torch threads on busy cores wait on each other: beside two other runs on 2 cores, two threads
    trained ten times slower than one (``docs/bench.md``), while on an idle machine they are the fastest."""
    cores = len(os.sched_getaffinity(0))
    return max(1, cores - round(os.getloadavg()[0]))


@contextlib.contextmanager
def seeded_torch(seed: int) -> Iterator[None]:
    """Run the block with torch's global generator seeded to ``seed``, then restore it.

    Module constructors draw their initial weights from the global generator; this makes them reproducible
    without disturbing anyone else's random stream. Only the CPU generator is seeded (modules are built on the
    CPU and moved after): ``torch.manual_seed`` would also queue a seeding of every accelerator backend, each
    formatting a stack trace, about a millisecond per call, which a classifier rebuilt at every refit pays.
    """
    with torch.random.fork_rng(devices=[]):
        torch.default_generator.manual_seed(seed)
        yield


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """``Linear → ReLU`` for each hidden width, then a final ``Linear`` to ``out_dim`` (no output activation)."""
    layers: list[nn.Module] = []
    width = in_dim
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, out_dim))
    return nn.Sequential(*layers)


@dataclass(frozen=True)
class EncoderConfig:
    """How observations become features."""

    kind: EncoderKind = "flatten"
    """``flatten`` (vectors as they are), ``mlp`` (symbolic states through an MLP), ``cnn`` (Nature-DQN torso)."""
    hidden: tuple[int, ...] = (256,)
    """Hidden widths of the ``mlp`` encoder; its last width is the feature size."""
    cnn_layers: tuple[tuple[int, int, int], ...] = ((32, 8, 4), (64, 4, 2), (64, 3, 1))
    """CNN convolutions as ``(out_channels, kernel, stride)``; the default is Nature-DQN's, the authors' IVF
    used the smaller ``((16, 8, 4), (32, 4, 2))``."""
    cnn_features: int = 256
    """Width of the fully connected layer after the CNN's convolutions."""
    pixel_scale: float = 1.0 / 255.0
    """Factor applied to image pixels before the CNN (uint8 pixels become ``[0, 1]``)."""

    def __post_init__(self) -> None:
        if self.kind not in ENCODER_KINDS:
            raise InputError(f"encoder kind {self.kind!r} unknown; valid: {', '.join(ENCODER_KINDS)}")
        if self.kind == "mlp" and (not self.hidden or min(self.hidden) < 1):
            raise InputError(f"mlp encoder needs positive hidden widths, got {self.hidden}")
        if not self.cnn_layers or any(min(layer) < 1 for layer in self.cnn_layers):
            raise InputError(
                f"cnn_layers must be non-empty (out_channels, kernel, stride) >= 1, got {self.cnn_layers}"
            )
        if self.cnn_features < 1:
            raise InputError(f"cnn_features must be >= 1, got {self.cnn_features}")
        if not self.pixel_scale > 0:
            raise InputError(f"pixel_scale must be > 0, got {self.pixel_scale}")


class Encoder(nn.Module):
    """Observations ``(B, *obs_shape)`` → features ``(B, out_dim)``."""

    def __init__(self, out_dim: int) -> None:
        super().__init__()
        self.out_dim = out_dim
        """Number of features per sample."""


class FlattenEncoder(Encoder):
    """The flattened observation."""

    def __init__(self, obs_shape: tuple[int, ...]) -> None:
        super().__init__(math.prod(obs_shape))

    def forward(self, obs: Tensor) -> Tensor:
        return obs.reshape(obs.shape[0], -1).to(torch.float32)


class MLPEncoder(Encoder):
    """An MLP (ReLU after every layer) on the flattened observation."""

    def __init__(self, obs_shape: tuple[int, ...], hidden: Sequence[int]) -> None:
        super().__init__(hidden[-1])
        self.net = nn.Sequential(mlp(math.prod(obs_shape), hidden[:-1], hidden[-1]), nn.ReLU())

    def forward(self, obs: Tensor) -> Tensor:
        return self.net(obs.reshape(obs.shape[0], -1).to(torch.float32))


class NatureCNNEncoder(Encoder):
    """DQN-style torso for ``(C, 84, 84)`` images: ReLU convolutions, then FC ``features`` + ReLU."""

    def __init__(
        self,
        obs_shape: tuple[int, ...],
        layers: Sequence[tuple[int, int, int]],
        features: int,
        pixel_scale: float,
    ) -> None:
        if len(obs_shape) != 3:
            raise InputError(f"the CNN encoder needs (C, H, W) observations, got shape {obs_shape}")
        super().__init__(features)
        self.pixel_scale = pixel_scale
        channels = obs_shape[0]
        convs: list[nn.Module] = []
        for out_channels, kernel, stride in layers:
            convs += [nn.Conv2d(channels, out_channels, kernel, stride=stride), nn.ReLU()]
            channels = out_channels
        self.conv = nn.Sequential(*convs, nn.Flatten())
        with torch.no_grad():
            n_flat = self.conv(torch.zeros(1, *obs_shape)).shape[1]
        self.fc = nn.Sequential(nn.Linear(n_flat, features), nn.ReLU())

    def forward(self, obs: Tensor) -> Tensor:
        return self.fc(self.conv(obs.to(torch.float32) * self.pixel_scale))


def make_encoder(cfg: EncoderConfig, obs_shape: tuple[int, ...]) -> Encoder:
    """Build the encoder ``cfg`` describes for observations of ``obs_shape``."""
    if cfg.kind == "flatten":
        return FlattenEncoder(obs_shape)
    if cfg.kind == "mlp":
        return MLPEncoder(obs_shape, cfg.hidden)
    return NatureCNNEncoder(obs_shape, cfg.cnn_layers, cfg.cnn_features, cfg.pixel_scale)


class StackedMLP(nn.Module):
    """``n`` independent MLPs with identical shapes evaluated in one batched pass (``baddbmm`` per layer).

    Weights are ``(n, in, out)``; each MLP is initialised like ``nn.Linear`` (uniform ``±1/sqrt(fan_in)``).
    With ``layer_norm`` every hidden layer's output is layer-normalised (its own gain and offset per member,
    starting at 1 and 0) before the ReLU.
    """

    def __init__(
        self, n: int, in_dim: int, hidden: Sequence[int], out_dim: int, layer_norm: bool = False
    ) -> None:
        super().__init__()
        if n < 1:
            raise InputError(f"a stacked MLP needs n >= 1 members, got {n}")
        widths = [in_dim, *hidden, out_dim]
        self.n = n
        self.layer_norm = layer_norm
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(widths):
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound)))
        self.norm_gains = nn.ParameterList()
        self.norm_offsets = nn.ParameterList()
        if layer_norm:
            for width in hidden:
                self.norm_gains.append(nn.Parameter(torch.ones(n, 1, width)))
                self.norm_offsets.append(nn.Parameter(torch.zeros(n, 1, width)))

    def forward(self, x: Tensor, members: int | None = None) -> Tensor:
        """``x`` ``(B, in)`` shared by all members → ``(n, B, out)``; ``members=k`` evaluates only the first k."""
        k = self.n if members is None else members
        h = x.unsqueeze(0).expand(k, *x.shape)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = torch.baddbmm(b[:k], h, w[:k])
            if i < last:
                if self.layer_norm:
                    h = nn.functional.layer_norm(h, h.shape[-1:], eps=LAYER_NORM_EPS)
                    h = torch.addcmul(self.norm_offsets[i][:k], h, self.norm_gains[i][:k])
                # In place is safe: baddbmm's backward does not need its output, relu's uses its own.
                h = h.relu_()
        return h


class CriticEnsemble(nn.Module):
    """``n_critics`` Q-functions sharing one encoder and computed in one batched pass: TD3's twin critics, the
    IVF's single one (the name says "ensemble", not "twin", because the IVF holds one).

    With ``act_dim > 0`` the action is appended to the features and each critic has ``n_outputs`` (usually one)
    outputs; with ``act_dim = 0`` (discrete actions) each critic outputs one value per action.
    """

    def __init__(
        self,
        encoder: Encoder,
        act_dim: int,
        hidden: Sequence[int],
        n_critics: int = 2,
        n_outputs: int = 1,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        if act_dim < 0 or n_outputs < 1:
            raise InputError(f"act_dim must be >= 0 and n_outputs >= 1, got {act_dim} and {n_outputs}")
        self.encoder = encoder
        self.act_dim = act_dim
        self.n_critics = n_critics
        self.heads = StackedMLP(n_critics, encoder.out_dim + act_dim, hidden, n_outputs, layer_norm)

    def forward(self, obs: Tensor, actions: Tensor | None = None, members: int | None = None) -> Tensor:
        """Q-values ``(n_critics, B, n_outputs)`` (only the first ``members`` critics if given)."""
        x = self.encoder(obs)
        if self.act_dim:
            if actions is None:
                raise InputError("this critic takes actions: pass actions (B, act_dim)")
            x = torch.cat([x, actions.to(x.dtype)], dim=1)
        return self.heads(x, members)


class Actor(nn.Module):
    """Deterministic policy ``tanh(MLP(features)) · max_action``; callable as ``actor(obs)``.

    The MLP is a one-member :class:`StackedMLP`, so TD3 trains it with the same hand-written passes as its critics.
    """

    def __init__(
        self, encoder: Encoder, act_dim: int, hidden: Sequence[int], max_action: float = 1.0
    ) -> None:
        super().__init__()
        self.encoder = encoder
        self.body = StackedMLP(1, encoder.out_dim, hidden, act_dim)
        self.max_action = max_action

    def forward(self, obs: Tensor) -> Tensor:
        return torch.tanh(self.body(self.encoder(obs))[0]) * self.max_action


def as_tensor(array: np.ndarray, device: torch.device | str = "cpu") -> Tensor:
    """A numpy array as a tensor (float64 becomes float32; other dtypes, e.g. uint8 pixels, are kept)."""
    arr = np.ascontiguousarray(array)
    if arr.dtype == np.float64:
        arr = arr.astype(np.float32)
    return torch.from_numpy(arr).to(device)


__all__ = [
    "ENCODER_KINDS",
    "Actor",
    "CriticEnsemble",
    "Encoder",
    "EncoderConfig",
    "EncoderKind",
    "FlattenEncoder",
    "MLPEncoder",
    "NatureCNNEncoder",
    "StackedMLP",
    "as_tensor",
    "free_cores",
    "make_encoder",
    "mlp",
    "seeded_torch",
    "set_torch_threads",
]
