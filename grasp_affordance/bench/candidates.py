"""The candidate pipeline's figures: IK against ikpy, grasp-sampler throughput, and a full set per task object.

The IK and sampler figures come from the stage benchmarks (:mod:`grasp_affordance.bench.ik`,
:mod:`grasp_affordance.bench.grasps`); the end-to-end figure is the wall time of :func:`generate_candidates`
for each built-in object with the default 50 grasps x 5 configurations, scene building included.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from grasp_affordance.bench.grasps import GraspBenchResult, run_grasp_benchmark
from grasp_affordance.bench.ik import IKBenchResult, run_ik_benchmark
from grasp_affordance.errors import InputError
from grasp_affordance.grasps.generate import CandidateConfig, generate_candidates
from grasp_affordance.models import OBJECT_NAMES, get_object

FULL_SET_TARGET_S = 30.0
"""Most wall time [s] a full 250-configuration set of a built-in object may take."""
IK_SPEEDUP_TARGET = 10.0
"""Least ratio of our IK's solves per second over ikpy's, at equal or better accuracy."""


@dataclass(frozen=True)
class SetTiming:
    """One full candidate set made for a built-in object."""

    name: str
    """Built-in object name."""
    seconds: float
    """Wall time of ``generate_candidates`` [s], everything included."""
    n_configurations: int
    """Configurations in the set."""
    n_grasps: int
    """Grasps in the set."""
    moving_fraction: float
    """Fraction of the configurations whose grasp is on the moving part."""


@dataclass(frozen=True)
class CandidatesBenchResult:
    """IK, grasp sampling and end-to-end set generation, with the pass/fail of each target."""

    seed: int
    """Seed of every stage."""
    ik: IKBenchResult
    """Our IK against ikpy on the same random reachable 6-D targets."""
    grasps: GraspBenchResult
    """Grasp-sampler throughput."""
    sets: tuple[SetTiming, ...]
    """One full set per built-in object."""

    @property
    def ik_target_met(self) -> bool:
        """Our IK is at least ``IK_SPEEDUP_TARGET`` times ikpy's rate and no less accurate (medians)."""
        ours, ikpy = self.ik.ours, self.ik.ikpy
        return (
            self.ik.speedup >= IK_SPEEDUP_TARGET
            and ours.median_pos_err_m <= ikpy.median_pos_err_m
            and ours.median_rot_err_rad <= ikpy.median_rot_err_rad
            and ours.success_rate >= ikpy.success_rate
        )

    @property
    def sets_target_met(self) -> bool:
        """Every full set took at most ``FULL_SET_TARGET_S``."""
        return all(s.seconds <= FULL_SET_TARGET_S for s in self.sets)

    def format(self) -> str:
        """The figures and target checks as printable text."""
        ik = self.ik
        lines = [f"candidate pipeline benchmark (seed {self.seed})", *ik.format()]
        lines.append(
            f"  IK target (>= {IK_SPEEDUP_TARGET:g}x ikpy at equal or better accuracy): "
            f"{'met' if self.ik_target_met else 'NOT met'} ({ik.speedup:.1f}x; median errors "
            f"{ik.ours.median_pos_err_m:.1e} m / {ik.ours.median_rot_err_rad:.1e} rad vs ikpy "
            f"{ik.ikpy.median_pos_err_m:.1e} m / {ik.ikpy.median_rot_err_rad:.1e} rad)"
        )
        lines += self.grasps.format()
        lines.append("full candidate sets (50 grasps x 5 IK solutions, scene building included)")
        for s in self.sets:
            lines.append(
                f"  {s.name:<6} {s.seconds:6.1f} s  {s.n_configurations} configurations, {s.n_grasps} grasps, "
                f"{100 * s.moving_fraction:.1f} % on the moving part"
            )
        lines.append(
            f"  full-set target (<= {FULL_SET_TARGET_S:g} s each): {'met' if self.sets_target_met else 'NOT met'}"
        )
        return "\n".join(lines)


def run_candidates_benchmark(
    seed: int = 0, n_ik_targets: int = 1000, n_ikpy: int = 200, objects: tuple[str, ...] = OBJECT_NAMES
) -> CandidatesBenchResult:
    """IK on ``n_ik_targets`` targets (ikpy on the first ``n_ikpy``), the sampler, and a full set per object."""
    unknown = [n for n in objects if n not in OBJECT_NAMES]
    if unknown or not objects:
        raise InputError(f"objects must be a non-empty selection of {OBJECT_NAMES}, got {objects}")
    ik = run_ik_benchmark(n_targets=n_ik_targets, seed=seed, n_ikpy=n_ikpy)
    grasps = run_grasp_benchmark(seed=seed)
    sets = []
    for name in objects:
        start = time.perf_counter()
        cs = generate_candidates(get_object(name), CandidateConfig(), seed=seed)
        sets.append(SetTiming(name, time.perf_counter() - start, len(cs), cs.n_grasps, cs.moving_fraction))
    return CandidatesBenchResult(seed=seed, ik=ik, grasps=grasps, sets=tuple(sets))


__all__ = [
    "FULL_SET_TARGET_S",
    "IK_SPEEDUP_TARGET",
    "CandidatesBenchResult",
    "SetTiming",
    "run_candidates_benchmark",
]
