"""Every file loader against damaged files: truncations, bit flips, wrong shapes, NaN and wrong dtypes.

Each case must end in the project's own error (``GraspAffordanceError``) or load cleanly, never in another
exception, and a loader must never leave a half-written file behind. Mutations are drawn from a seeded
generator, so a failure reproduces.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from test_candidates import _tiny_set

from grasp_affordance.errors import GraspAffordanceError
from grasp_affordance.grasps.candidates import CandidateSet
from grasp_affordance.runs import MetricsTable, RunDir, load_checkpoint, save_checkpoint
from grasp_affordance.runs.start_cache import cached_start_observations

ROUNDS = 40


def _mutations(data: bytes, rng: np.random.Generator) -> list[bytes]:
    """Damaged copies of ``data``: truncated, bit-flipped, zeroed, duplicated, emptied."""
    out = [b"", data[: len(data) // 2], data[:-1], data + data[: len(data) // 3]]
    for _ in range(ROUNDS):
        flipped = bytearray(data)
        for i in rng.integers(0, len(data), size=int(rng.integers(1, 8))):
            flipped[i] ^= 1 << int(rng.integers(8))
        out.append(bytes(flipped))
        start = int(rng.integers(0, len(data)))
        out.append(data[:start] + bytes(min(64, len(data) - start)) + data[start + 64 :])
    return out


def _assert_clean(load: Callable[[Path], Any], path: Path, blobs: list[bytes]) -> int:
    """Write each blob to ``path`` and load it; returns how many loaded cleanly."""
    loaded = 0
    for blob in blobs:
        path.write_bytes(blob)
        try:
            load(path)
            loaded += 1
        except GraspAffordanceError as exc:
            assert "\n" not in str(exc), f"multi-line error: {exc}"
    leftovers = [p for p in path.parent.iterdir() if p.name.startswith(".") and ".tmp" in p.name]
    assert not leftovers, leftovers
    return loaded


def test_candidate_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    good = _tiny_set().save(tmp_path / "good.npz").read_bytes()
    _assert_clean(CandidateSet.load, tmp_path / "bad.npz", _mutations(good, rng))
    # Well-formed zips with the wrong content: dtypes, shapes, NaN, no metadata.
    arrays = dict(_tiny_set().arrays())
    meta = json.dumps({"format_version": 1})
    variants: list[dict[str, Any]] = [
        {**arrays, "qpos": arrays["qpos"].astype(np.float32)[:, :6]},
        {**arrays, "qpos": np.full_like(arrays["qpos"], np.nan)},
        {**arrays, "grasp_index": arrays["grasp_index"].astype(np.float64) + 0.5},
        {**arrays, "grasp_geom": np.arange(len(arrays["qpos"]))},
        {**arrays, "T_world_grasp": np.ones((len(arrays["qpos"]), 4, 4))},
        {k: v for k, v in arrays.items() if k != "on_moving_part"},
    ]
    blobs = []
    for variant in variants:
        path = tmp_path / "variant.npz"
        np.savez(path, metadata=np.array(meta), **variant)
        blobs.append(path.read_bytes())
    path = tmp_path / "no_meta.npz"
    np.savez(path, **arrays)
    blobs.append(path.read_bytes())
    assert _assert_clean(CandidateSet.load, tmp_path / "bad.npz", blobs) == 0


def test_checkpoints(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    state = {
        "weights": torch.arange(2000.0),
        "replay": np.arange(40_000, dtype=np.float32).reshape(-1, 4),
        "rng": {"state": 12345, "name": "PCG64"},
    }
    good = save_checkpoint(tmp_path / "ok", 3, state).read_bytes()
    _assert_clean(load_checkpoint, tmp_path / "ckpt_0000003.pt", _mutations(good, rng))


def test_metrics_tables(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    table = MetricsTable(tmp_path / "good.csv")
    table.append([{"episode": e, "success": e % 2 == 0, "loss": e / 7} for e in range(1, 30)])
    good = table.path.read_bytes()

    def load(path: Path) -> None:
        t = MetricsTable(path)
        t.read_columns()
        t.truncate(10)

    blobs = [
        *_mutations(good, rng),
        good.replace(b"\n", b"\r"),
        b"\xff\xfe\x00garbage",
        b"episode\n\n\n,,,\n",
    ]
    _assert_clean(load, tmp_path / "bad.csv", blobs)


def test_run_directories(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    run = RunDir.create(tmp_path / "run", "manipulation", {"task": "door", "seed": 0})
    good = run.config_path.read_bytes()

    def load(path: Path) -> None:
        opened = RunDir.open(path.parent)
        opened.config()
        _ = opened.runner

    blobs = [*_mutations(good, rng), b"[]", b'{"format_version": 1, "runner": "x", "config": 3}']
    _assert_clean(load, run.config_path, blobs)


def test_start_observation_caches(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    place = tmp_path / "cache"
    fresh = np.arange(12, dtype=np.float32).reshape(3, 4)
    cached_start_observations("k", (3, 4), lambda: fresh, [place])
    good = (place / "k.npy").read_bytes()
    shapes = [np.zeros((4, 3), np.float32), np.full((3, 4), np.nan, np.float32), np.zeros(12, np.int64)]

    def load(path: Path) -> None:
        got = cached_start_observations("k", (3, 4), lambda: fresh, [place])
        assert got.shape == (3, 4) and np.all(np.isfinite(got))

    blobs = _mutations(good, rng)
    for array in shapes:
        np.save(tmp_path / "shape.npy", array)
        blobs.append((tmp_path / "shape.npy").read_bytes())
    assert _assert_clean(load, place / "k.npy", blobs) == len(blobs)  # a damaged cache is only recomputed


@pytest.mark.parametrize("member", ["qpos.npy", "metadata.npy"])
def test_a_candidate_file_with_one_damaged_member(tmp_path: Path, member: str) -> None:
    good = _tiny_set().save(tmp_path / "good.npz")
    damaged = tmp_path / "damaged.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(damaged, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, data[: len(data) // 2] if item.filename == member else data)
    with pytest.raises(GraspAffordanceError):
        CandidateSet.load(damaged)


def test_montezuma_start_state_files(tmp_path: Path) -> None:
    from hrl.montezuma import OPTIONS, StartStates

    rng = np.random.default_rng(5)
    n, k = 2, len(OPTIONS)
    good = StartStates(
        states=rng.integers(0, 255, (n, 32), dtype=np.uint8),
        state_lengths=np.array([32, 20]),
        frames=rng.integers(0, 255, (n, 4, 84, 84), dtype=np.uint8),
        positions=np.array([[77, 235], [20, 148]]),
        skull_x=np.array([60, 61]),
        goal_frames=np.zeros((k, 84, 84), np.uint8),
        goal_positions=np.zeros((k, 2), np.int64),
    )
    path = good.save(tmp_path / "good.npz")
    assert StartStates.load(path).state(1) == good.state(1)
    blobs = _mutations(path.read_bytes(), rng)
    arrays = dict(np.load(path, allow_pickle=False))
    for name, bad in [
        ("frames", arrays["frames"].astype(np.float32)),
        ("states", arrays["states"][:, :0]),
        ("state_lengths", np.array([33, 0])),
        ("positions", arrays["positions"][:1]),
        ("format_version", np.array([1, 2])),
    ]:
        np.savez(tmp_path / "variant.npz", **{**arrays, name: bad})
        blobs.append((tmp_path / "variant.npz").read_bytes())
    assert _assert_clean(StartStates.load, tmp_path / "bad.npz", blobs) < len(blobs)
