"""Throughput of the grasp sampler on a synthetic lever: GPG search end to end, and the exact hand check alone.

The lever is a 2 cm bar (the moving part) held by two posts on a base plate, standing on a table slab.
The collision stage is timed on its own over every GPG pose of the run (jaw flips included), so its rate is
the number of open-hand poses checked exactly per second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from grasp_affordance.bench import BenchResult, timed
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.hand import JAW_FLIP, HandCollisionChecker, load_panda_hand
from grasp_affordance.grasps.sampler import GraspSamplerConfig, sample_grasps
from grasp_affordance.models.geometry import GeomMesh


@dataclass(frozen=True)
class GraspBenchResult(BenchResult):
    """Grasp-sampling throughput on the synthetic lever."""

    seed: int
    """Seed of the sampler's generator."""
    num_samples: int
    """Seed points asked for."""
    n_cloud_points: int
    """Surface points the search ran on."""
    n_hands: int
    """GPG hands that passed the slab checks."""
    n_poses_checked: int
    """Grip-site poses run through the exact collision check."""
    n_grasps: int
    """Collision-free grasps returned."""
    n_on_moving_part: int
    """Of those, grasps that close on the moving bar."""
    seconds: float
    """Wall time of one ``sample_grasps`` call, hand model already cached [s]."""
    samples_per_s: float
    """Seed points processed per second, end to end."""
    checker_build_s: float
    """Time to build the obstacle BVHs of the scene once [s]."""
    poses_checked_per_s: float
    """Open-hand poses checked exactly (python-fcl + containment) per second, collision stage alone."""

    def format(self) -> list[str]:
        """Printable lines."""
        return [
            f"grasp sampler on a synthetic lever (seed {self.seed}, {self.n_cloud_points} surface points)",
            f"  {self.num_samples} seeds -> {self.n_hands} GPG hands -> {self.n_poses_checked} poses checked "
            f"-> {self.n_grasps} collision-free grasps ({self.n_on_moving_part} on the moving bar)",
            f"  end to end: {self.seconds:.3f} s, {self.samples_per_s:.0f} samples/s",
            f"  exact hand check: {self.poses_checked_per_s:.0f} poses/s (BVH build {self.checker_build_s:.3f} s)",
        ]


def lever_scene() -> list[GeomMesh]:
    """A lever-like object on a table in the world frame: base plate, two posts, a moving bar [m]."""
    at = trimesh.transformations.translation_matrix
    plate = trimesh.creation.box((0.24, 0.10, 0.02), transform=at([0.0, 0.0, 0.01]))
    posts = [trimesh.creation.box((0.02, 0.02, 0.10), transform=at([x, 0.0, 0.07])) for x in (-0.09, 0.09)]
    bar = trimesh.creation.cylinder(radius=0.01, height=0.16, sections=32)
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    bar.apply_translation([0.0, 0.0, 0.11])
    table = trimesh.creation.box((1.0, 1.0, 0.05), transform=at([0.0, 0.0, -0.025]))
    return [
        GeomMesh("Lever_base", "Lever_root", False, plate),
        GeomMesh("Lever_post_left", "Lever_root", False, posts[0]),
        GeomMesh("Lever_post_right", "Lever_root", False, posts[1]),
        GeomMesh("Lever_bar", "Lever_lever", True, bar),
        GeomMesh("table_collision", "table", False, table, kind="table"),
    ]


def run_grasp_benchmark(seed: int = 0, num_samples: int = 300) -> GraspBenchResult:
    """Sample grasps on :func:`lever_scene` and time the search and the exact collision stage."""
    if num_samples < 1:
        raise InputError(f"num_samples must be >= 1, got {num_samples}")
    scene = lever_scene()
    hand = load_panda_hand()
    cfg = GraspSamplerConfig(num_samples=num_samples)
    grasps, seconds = timed(lambda: sample_grasps(scene, cfg, np.random.default_rng(seed)))
    checker, build = timed(lambda: HandCollisionChecker(hand, [g.mesh for g in scene]))
    # Re-create every pose the run checked: all GPG hands of the same seed, both jaw orders.
    proposals = sample_grasps(
        scene,
        GraspSamplerConfig(num_samples=num_samples, check_collisions=False, jaw_flips=False),
        np.random.default_rng(seed),
    )
    T = proposals.T_world_grasp
    T = np.concatenate([T, T @ JAW_FLIP])
    _, check = timed(lambda: checker.collides(T))
    return GraspBenchResult(
        seed=seed,
        num_samples=num_samples,
        n_cloud_points=grasps.stats.n_cloud_points,
        n_hands=grasps.stats.n_hands,
        n_poses_checked=grasps.stats.n_poses_checked,
        n_grasps=len(grasps),
        n_on_moving_part=int(grasps.on_moving_part.sum()),
        seconds=seconds,
        samples_per_s=grasps.stats.n_samples / seconds,
        checker_build_s=build,
        poses_checked_per_s=len(T) / check,
    )


__all__ = ["GraspBenchResult", "lever_scene", "run_grasp_benchmark"]
