"""IK speed and accuracy: our LM solver (:func:`grasp_affordance.kinematics.solve_ik`) against ikpy.

Targets are full 6-D poses of the grip frame, FK of configurations drawn uniformly at least
``IKConfig.margin_rad`` inside the joint limits, so every target has a solution the tasks accept. Both
solvers get the same targets, the same joint box (limits shrunk by the margin), the same success tolerance
and random restarts from seeds of their own generator, independent of the one that made the targets. ikpy
(``orientation_mode="all"``, chain built from Pinocchio's joint placements, so its FK is ours) costs about
20 ms per attempt, so it runs on the first ``n_ikpy`` targets only.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from grasp_affordance.bench import BenchResult, timed
from grasp_affordance.errors import InputError
from grasp_affordance.kinematics import IKConfig, PandaKinematics, solve_ik
from grasp_affordance.models.se3 import FloatArray, pose_error


@dataclass(frozen=True)
class SolverStats:
    """What one solver achieved on its targets."""

    name: str
    """Solver label."""
    n_targets: int
    """Targets given to this solver."""
    seconds: float
    """Wall time over all its targets [s], restarts included."""
    solves_per_s: float
    """Successful solves per second of wall time."""
    success_rate: float
    """Fraction of targets solved within the tolerances."""
    mean_attempts: float
    """Seeds tried per target, on average."""
    median_pos_err_m: float
    """Median over targets of the final position error [m] (best attempt when unsolved)."""
    median_rot_err_rad: float
    """Median over targets of the final rotation error [rad]."""
    max_pos_err_solved_m: float
    """Largest position error [m] among the solved targets (NaN when none)."""


@dataclass(frozen=True)
class IKBenchResult(BenchResult):
    """Our IK against ikpy on the same random reachable targets."""

    DERIVED = ("speedup",)

    seed: int
    """Seed of the target generator (solver seeds are derived from it, independently)."""
    pos_tol_m: float
    """Position tolerance [m] of a success, for both solvers."""
    rot_tol_rad: float
    """Rotation tolerance [rad] of a success, for both solvers."""
    ours: SolverStats
    """Our solver on all ``ours.n_targets`` targets."""
    ours_on_ikpy_subset: SolverStats
    """Our solver on the first ``ikpy.n_targets`` targets only, the set ikpy saw."""
    ikpy: SolverStats
    """ikpy on the first ``ikpy.n_targets`` targets (a subset, because it is slow)."""

    @property
    def speedup(self) -> float:
        """Ratio of successful solves per second, ours (all targets) over ikpy's."""
        return self.ours.solves_per_s / self.ikpy.solves_per_s if self.ikpy.solves_per_s > 0 else float("inf")

    def format(self) -> list[str]:
        """Printable lines."""
        lines = [
            f"IK on random reachable 6-D grip-frame targets (seed {self.seed}); success = within "
            f"{self.pos_tol_m:g} m and {self.rot_tol_rad:g} rad, joints >= margin inside limits",
        ]
        for s in (self.ours, self.ours_on_ikpy_subset, self.ikpy):
            lines.append(
                f"  {s.name:<22} {s.n_targets:5d} targets  {s.solves_per_s:8.1f} solves/s  "
                f"({1e3 * s.seconds / max(s.n_targets, 1):7.2f} ms/target)  success {100 * s.success_rate:5.1f} %  "
                f"attempts {s.mean_attempts:5.2f}  median err {s.median_pos_err_m:.1e} m / "
                f"{s.median_rot_err_rad:.1e} rad"
            )
        lines.append(f"  speedup (solves/s, ours / ikpy): {self.speedup:.1f}x")
        return lines


def _stats(name: str, seconds: float, outcomes: list[tuple[bool, float, float, int]]) -> SolverStats:
    """A solver's figures from its ``(solved, position err [m], rotation err [rad], attempts)`` per target."""
    ok, pos, rot, attempts = (list(col) for col in zip(*outcomes, strict=True))
    solved = [p for p, o in zip(pos, ok, strict=True) if o]
    return SolverStats(
        name=name,
        n_targets=len(ok),
        seconds=seconds,
        solves_per_s=sum(ok) / seconds if seconds > 0 else 0.0,
        success_rate=float(np.mean(ok)),
        mean_attempts=float(np.mean(attempts)),
        median_pos_err_m=float(np.median(pos)),
        median_rot_err_rad=float(np.median(rot)),
        max_pos_err_solved_m=max(solved) if solved else float("nan"),
    )


def ikpy_chain(kin: PandaKinematics, margin_rad: float) -> Any:
    """An ikpy Chain (base frame → grip frame) from Pinocchio's joint placements; bounds shrunk by the margin."""
    try:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink
    except ModuleNotFoundError as exc:
        raise InputError("the IK benchmark needs ikpy: pip install 'grasp-affordance[dev]'") from exc
    model = kin.model
    links: list[Any] = [OriginLink()]
    for j in range(1, model.njoints):
        if model.joints[j].shortname() != "JointModelRZ":
            raise InputError(
                f"ikpy chain expects revolute-z joints, {model.names[j]} is {model.joints[j].shortname()}"
            )
        placement = model.jointPlacements[j]
        links.append(
            URDFLink(
                model.names[j],
                placement.translation.copy(),
                pin.rpy.matrixToRpy(placement.rotation),
                rotation=np.array([0.0, 0.0, 1.0]),
                bounds=(kin.lower_rad[j - 1] + margin_rad, kin.upper_rad[j - 1] - margin_rad),
            )
        )
    grip = model.frames[kin.grip_frame_id].placement
    links.append(
        URDFLink("grip", grip.translation.copy(), pin.rpy.matrixToRpy(grip.rotation), joint_type="fixed")
    )
    return Chain(links, active_links_mask=[False] + [True] * (model.njoints - 1) + [False])


def _ikpy_solve(
    chain: Any, T_base_target: FloatArray, cfg: IKConfig, max_attempts: int, rng: np.random.Generator
) -> tuple[bool, float, float, int]:
    """(solved, position error [m], rotation error [rad], attempts) of ikpy with random restarts."""
    lo, hi = chain_bounds(chain)
    best = (np.inf, np.inf)
    for n in range(1, max_attempts + 1):
        with warnings.catch_warnings():
            # ikpy warns about seeds it nudges off its bounds; the seeds are inside them.
            warnings.simplefilter("ignore")
            sol = chain.inverse_kinematics_frame(
                T_base_target, initial_position=np.r_[0.0, rng.uniform(lo, hi), 0.0], orientation_mode="all"
            )
        pos, rot = (float(e) for e in pose_error(chain.forward_kinematics(sol), T_base_target))
        if pos < cfg.pos_tol_m and rot < cfg.rot_tol_rad:
            return True, pos, rot, n
        if pos + rot < sum(best):
            best = (pos, rot)
    return False, best[0], best[1], max_attempts


def chain_bounds(chain: Any) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds [rad] (7,) of the active links of an :func:`ikpy_chain`."""
    bounds = np.array([link.bounds for link in chain.links[1:-1]], dtype=np.float64)
    return bounds[:, 0], bounds[:, 1]


def _run_ikpy(
    kin: PandaKinematics,
    targets_world: FloatArray,
    cfg: IKConfig,
    max_attempts: int,
    rng: np.random.Generator,
) -> SolverStats:
    chain = ikpy_chain(kin, cfg.margin_rad)
    results, seconds = timed(
        lambda: [_ikpy_solve(chain, kin.T_base_world @ T, cfg, max_attempts, rng) for T in targets_world]
    )
    return _stats("ikpy 4.2", seconds, results)


def _run_ours(
    name: str, kin: PandaKinematics, targets_world: FloatArray, cfg: IKConfig, rng: np.random.Generator
) -> SolverStats:
    results, seconds = timed(lambda: [solve_ik(kin, T, rng, cfg) for T in targets_world])
    return _stats(name, seconds, [(r.success, r.pos_err_m, r.rot_err_rad, r.attempts) for r in results])


def run_ik_benchmark(
    n_targets: int = 1000,
    seed: int = 0,
    n_ikpy: int = 200,
    ikpy_max_attempts: int = 5,
    cfg: IKConfig | None = None,
) -> IKBenchResult:
    """Solve ``n_targets`` random reachable targets with ours and the first ``n_ikpy`` of them with ikpy.

    ikpy gets up to ``ikpy_max_attempts`` random seeds per target, stopping at the first within tolerance.
    ``cfg`` (default :class:`IKConfig`) sets our solver, the tolerances and the joint margin of both.
    """
    cfg = cfg if cfg is not None else IKConfig()
    if n_targets < 1 or not 1 <= n_ikpy <= n_targets:
        raise InputError(f"need n_targets >= 1 and 1 <= n_ikpy <= n_targets, got {n_targets}, {n_ikpy}")
    if ikpy_max_attempts < 1:
        raise InputError(f"ikpy_max_attempts must be >= 1, got {ikpy_max_attempts}")
    kin = PandaKinematics()
    target_rng, ours_rng, subset_rng, ikpy_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
    )
    targets = kin.fk_batch(kin.random_q(target_rng, n_targets, margin_rad=cfg.margin_rad))
    return IKBenchResult(
        seed=seed,
        pos_tol_m=cfg.pos_tol_m,
        rot_tol_rad=cfg.rot_tol_rad,
        ours=_run_ours("ours (LM + restarts)", kin, targets, cfg, ours_rng),
        ours_on_ikpy_subset=_run_ours("ours, ikpy's subset", kin, targets[:n_ikpy], cfg, subset_rng),
        ikpy=_run_ikpy(kin, targets[:n_ikpy], cfg, ikpy_max_attempts, ikpy_rng),
    )


__all__ = ["IKBenchResult", "SolverStats", "ikpy_chain", "run_ik_benchmark"]
