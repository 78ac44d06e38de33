"""Sweeps: skip finished runs, retry failures (resuming), report; on the process pool and on a local Ray."""

from __future__ import annotations

from pathlib import Path

import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.runs import RunDir, SweepConfig, SweepJob, run_sweep


def fake_run(config: dict, out: Path) -> dict:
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


def _jobs(root: Path, fails: list[int]) -> list[SweepJob]:
    return [
        SweepJob(f"job{i}", {"fail": f, "value": 10 * i}, root / f"job{i}", {"i": i})
        for i, f in enumerate(fails)
    ]


def test_pool_retries_then_reports(tmp_path):
    jobs = _jobs(tmp_path, [0, 1, 5])
    seen = []
    outcomes = run_sweep(fake_run, jobs, SweepConfig(workers=2, retries=1), on_outcome=seen.append)
    assert [o.job.name for o in outcomes] == ["job0", "job1", "job2"]
    assert [o.status for o in outcomes] == ["done", "done", "failed"]
    assert [o.attempts for o in outcomes] == [1, 2, 2]
    assert outcomes[1].summary == {"value": 10, "attempt": 2}
    assert outcomes[2].summary is None
    assert outcomes[2].error == "RuntimeError: attempt 2 crashed"
    assert sorted(o.job.name for o in seen) == ["job0", "job1", "job2"]


def test_finished_runs_are_skipped(tmp_path):
    jobs = _jobs(tmp_path, [0, 0])
    fake_run(jobs[0].config, jobs[0].out)
    outcomes = run_sweep(fake_run, jobs, SweepConfig(workers=1))
    assert [o.status for o in outcomes] == ["skipped", "done"]
    assert outcomes[0].attempts == 0
    assert outcomes[0].summary == {"value": 0, "attempt": 1}
    assert (tmp_path / "job0" / "tries").read_text() == "1"


def test_sweep_config_is_validated(tmp_path):
    with pytest.raises(InputError, match="workers"):
        SweepConfig(workers=0)
    with pytest.raises(InputError, match="retries"):
        SweepConfig(retries=-1)
    with pytest.raises(InputError, match="ray_address"):
        SweepConfig(ray_address=" ")
    jobs = _jobs(tmp_path, [0]) * 2
    with pytest.raises(InputError, match="unique"):
        run_sweep(fake_run, jobs, SweepConfig())
