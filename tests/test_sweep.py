"""Sweeps: skip finished runs, retry failures (resuming), report; on the process pool and on a local Ray."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.runs import RunDir, SweepConfig, SweepJob, SweepOutcome, run_sweep


def fake_run(config: dict[str, Any], out: Path) -> dict[str, Any]:
    """A run function: fails ``config['fail']`` times (counted on disk, like a crash) before finishing."""
    run = RunDir(out) if (out / "config.json").exists() else RunDir.create(out, "fake", config)
    tries = out / "tries"
    n = int(tries.read_text()) + 1 if tries.exists() else 1
    tries.write_text(str(n))
    if n <= config["fail"]:
        raise RuntimeError(f"attempt {n} crashed\nsecond line")
    summary = {"value": config["value"], "attempt": n}
    run.write_summary(summary)
    return summary


def interrupted_run(config: dict[str, Any], out: Path) -> dict[str, Any]:
    """A run function whose run is stopped by Ctrl-C (as a run that checkpoints and re-raises)."""
    out.mkdir(parents=True)
    raise KeyboardInterrupt


def _jobs(root: Path, fails: list[int]) -> list[SweepJob]:
    return [
        SweepJob(f"job{i}", {"fail": f, "value": 10 * i}, root / f"job{i}", {"i": i})
        for i, f in enumerate(fails)
    ]


def test_pool_retries_then_reports(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path, [0, 1, 5])
    seen: list[SweepOutcome] = []
    outcomes = run_sweep(fake_run, jobs, SweepConfig(workers=2, retries=1), on_outcome=seen.append)
    assert [o.job.name for o in outcomes] == ["job0", "job1", "job2"]
    assert [o.status for o in outcomes] == ["done", "done", "failed"]
    assert [o.attempts for o in outcomes] == [1, 2, 2]
    assert outcomes[1].summary == {"value": 10, "attempt": 2}
    assert outcomes[2].summary is None
    assert outcomes[2].error == "RuntimeError: attempt 2 crashed"
    assert sorted(o.job.name for o in seen) == ["job0", "job1", "job2"]


def test_an_interrupted_sweep_starts_no_further_run(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path, [0, 0, 0, 0])
    with pytest.raises(KeyboardInterrupt):
        run_sweep(interrupted_run, jobs, SweepConfig(workers=2))
    # The two waiting runs were never handed to the pool. (The first run to stop stops the sweep, which stops
    # the other in flight, perhaps before it made its directory.)
    made = {p.name for p in tmp_path.iterdir()}
    assert made and made <= {"job0", "job1"}


def test_finished_runs_are_skipped(tmp_path: Path) -> None:
    jobs = _jobs(tmp_path, [0, 0])
    fake_run(jobs[0].config, jobs[0].out)
    outcomes = run_sweep(fake_run, jobs, SweepConfig(workers=1))
    assert [o.status for o in outcomes] == ["skipped", "done"]
    assert outcomes[0].attempts == 0
    assert outcomes[0].summary == {"value": 0, "attempt": 1}
    assert (tmp_path / "job0" / "tries").read_text() == "1"


@dataclass(frozen=True)
class Budget:
    """A config with an episode budget, as the runners' are."""

    episodes: int


def budget_run(config: Budget, out: Path) -> dict[str, Any]:
    """A run function that records the budget it ran to."""
    run = RunDir(out) if (out / "config.json").exists() else RunDir.create(out, "fake", asdict(config))
    run.write_config("fake", asdict(config))
    run.write_summary({"episodes": config.episodes})
    return {"episodes": config.episodes}


def test_a_larger_budget_takes_finished_runs_on_and_a_smaller_one_skips_them(tmp_path: Path) -> None:
    def sweep(episodes: int) -> list[str]:
        jobs = [SweepJob("job", Budget(episodes), tmp_path / "job")]
        return [o.status for o in run_sweep(budget_run, jobs, SweepConfig())]

    assert sweep(2) == ["done"]
    assert sweep(2) == ["skipped"]
    assert sweep(1) == ["skipped"]
    assert sweep(3) == ["done"] and RunDir(tmp_path / "job").read_summary() == {"episodes": 3}


def test_sweep_config_is_validated(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="workers"):
        SweepConfig(workers=0)
    with pytest.raises(InputError, match="retries"):
        SweepConfig(retries=-1)
    with pytest.raises(InputError, match="ray_address"):
        SweepConfig(ray_address=" ")
    jobs = _jobs(tmp_path, [0]) * 2
    with pytest.raises(InputError, match="unique"):
        run_sweep(fake_run, jobs, SweepConfig())


# -- the real training runner through both backends ----------------------------------------------------------


def _tiny_jobs(root: Path) -> list[SweepJob]:
    from test_runs import tiny_config, write_tiny_candidates

    from grasp_affordance.runs import train_grid

    candidates = write_tiny_candidates(root / "door.npz")
    base = tiny_config(candidates, episodes=2, eval_every=2, eval_starts=1, max_episode_steps=15)
    configs = train_grid(base, ["door"], ["random", "ivf"], ["count"], [0])
    return [SweepJob(c.name, c, root / "sweep" / c.name, {"learner": c.learner}) for c in configs]


def test_training_sweep_on_the_process_pool(tmp_path: Path) -> None:
    from grasp_affordance.runs import train_job

    jobs = _tiny_jobs(tmp_path)
    assert [j.name for j in jobs] == ["door_random_none_s0", "door_ivf_count_s0"]
    # One real run is enough here: the pool's scheduling and retries are tested above with a cheap run function.
    outcomes = run_sweep(train_job, jobs[1:], SweepConfig(workers=1))
    assert [o.status for o in outcomes] == ["done"], [o.error for o in outcomes]
    assert outcomes[0].summary is not None and outcomes[0].summary["episodes"] == 2
    assert RunDir(jobs[1].out).finished
    again = run_sweep(train_job, jobs[1:], SweepConfig(workers=1))
    assert [o.status for o in again] == ["skipped"]


@pytest.fixture
def local_ray() -> Iterator[Any]:
    ray = pytest.importorskip("ray")
    # A loaded 2-core machine can take longer than Ray's default to start a worker that imports torch.
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        _system_config={"worker_register_timeout_seconds": 300},
    )
    yield ray
    ray.shutdown()


def test_training_sweep_on_a_local_ray(tmp_path: Path, local_ray: Any) -> None:
    from grasp_affordance.runs import train_job

    jobs = _tiny_jobs(tmp_path)
    outcomes = run_sweep(train_job, jobs, SweepConfig(ray_address="auto"))
    assert [o.status for o in outcomes] == ["done", "done"], [o.error for o in outcomes]
    assert [(o.summary or {}).get("learner") for o in outcomes] == ["random", "ivf"]
    assert all(RunDir(j.out).finished for j in jobs)


# A sweep in a process of its own, whose one run beats until it is told to stop, then records that it
# checkpointed (as the engine's loop does under DeferredInterrupt) and stops.
_STOPPABLE_SWEEP = """
import os, sys, time
from pathlib import Path
from grasp_affordance.runs import SweepConfig, SweepJob, run_sweep
from grasp_affordance.runs.checkpoint import DeferredInterrupt


def beating_run(config, out):
    out.mkdir(parents=True, exist_ok=True)
    (out / "pid").write_text(str(os.getpid()))
    with DeferredInterrupt("stopping") as interrupt:
        while not interrupt.requested:
            (out / "beat").write_text(str(time.time()))
            time.sleep(0.05)
    (out / "checkpointed").write_text("yes")
    raise KeyboardInterrupt


if __name__ == "__main__":
    run_sweep(beating_run, [SweepJob("job", {}, Path(sys.argv[1]))], SweepConfig(workers=1))
"""


def _wait_for(condition: Any, what: str, seconds: float = 60.0) -> None:
    import time

    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.1)


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process states from /proc")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_a_stopped_sweep_leaves_no_worker_behind(tmp_path: Path, sig: str) -> None:
    """SIGTERM to the sweep passes on to its worker; SIGKILL leaves the worker to notice. Either way the run
    checkpoints and its worker ends, and the worker was not stopped twice (which skips the checkpoint)."""
    import os
    import signal
    import subprocess
    import sys

    script = tmp_path / "sweep_child.py"
    script.write_text(_STOPPABLE_SWEEP)
    out = tmp_path / "run"
    sweep = subprocess.Popen([sys.executable, str(script), str(out)], stderr=subprocess.DEVNULL)
    try:
        _wait_for(lambda: (out / "beat").exists(), "the run to start", seconds=180.0)
        worker = int((out / "pid").read_text())
        sweep.send_signal(getattr(signal, sig))
        sweep.wait(timeout=60)
        _wait_for(lambda: _gone(worker), f"worker {worker} to end")
    finally:
        if sweep.poll() is None:
            sweep.kill()
        if (out / "pid").exists() and not _gone(pid := int((out / "pid").read_text())):
            os.kill(pid, signal.SIGKILL)
    assert (out / "checkpointed").read_text() == "yes"
    assert sweep.returncode != 0
