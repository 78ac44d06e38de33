import json
from pathlib import Path

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from grasp_affordance.grasps.candidates import FORMAT_VERSION, CandidateSet
from grasp_affordance.models.robot import ARM_JOINT_LIMITS_RAD
from grasp_affordance.models.se3 import make_pose, rotation_about


def _tiny_set(n: int = 6) -> CandidateSet:
    rng = np.random.default_rng(0)
    T = np.stack(
        [make_pose(rng.normal(size=3), rotation_about(rng.normal(size=3), rng.normal())) for _ in range(n)]
    )
    return CandidateSet(
        qpos=rng.uniform(ARM_JOINT_LIMITS_RAD[:, 0], ARM_JOINT_LIMITS_RAD[:, 1], size=(n, 7)),
        T_world_grasp=T,
        grasp_index=np.arange(n) // 2,
        on_moving_part=np.arange(n) % 3 == 0,
        grasp_geom=np.array(["Lever_lever"] * n),
        grasp_body=np.array(["Lever_link"] * n),
        ik_pos_err_m=np.full(n, 1e-5),
        ik_rot_err_rad=np.full(n, 1e-4),
        metadata={"object": {"name": "lever"}, "seed": 0},
    )


def test_save_load_round_trip(tmp_path: Path) -> None:
    cs = _tiny_set()
    path = cs.save(tmp_path / "c.npz")
    back = CandidateSet.load(path)
    for name, value in cs.arrays().items():
        np.testing.assert_array_equal(getattr(back, name), value)
    assert back.metadata["format_version"] == FORMAT_VERSION
    assert back.metadata["object"] == {"name": "lever"}
    assert len(back) == 6 and back.n_grasps == 3
    assert back.moving_fraction == pytest.approx(2 / 6)
    assert not list(tmp_path.glob(".*tmp*")), "no temporary file may be left behind"


def test_subset_keeps_rows() -> None:
    cs = _tiny_set()
    sub = cs.subset([4, 1])
    np.testing.assert_array_equal(sub.qpos, cs.qpos[[4, 1]])
    assert sub.metadata["subset_of"] == 6


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        CandidateSet.load(tmp_path / "nope.npz")


def test_corrupt_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.npz"
    p.write_bytes(b"not a zip at all")
    with pytest.raises(InputError, match="not a readable"):
        CandidateSet.load(p)


def _rewrite(tmp_path: Path, **changes: object) -> Path:
    cs = _tiny_set()
    arrays: dict[str, object] = dict(cs.arrays())
    meta = dict(cs.metadata, format_version=FORMAT_VERSION)
    for k, v in changes.items():
        if v is None:
            arrays.pop(k, None)
        elif k == "metadata":
            meta = v  # type: ignore[assignment]
        else:
            arrays[k] = v
    p = tmp_path / "edited.npz"
    np.savez(p, metadata=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]
    return p


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"qpos": None}, "lacks the arrays"),
        ({"qpos": np.zeros((6, 6))}, "expected"),
        ({"qpos": np.full((6, 7), np.nan)}, "non-finite"),
        ({"qpos": np.full((6, 7), 100.0)}, "outside the Panda's joint limits"),
        ({"T_world_grasp": np.zeros((6, 4, 4))}, "rigid"),
        ({"grasp_index": np.arange(5)}, "rows"),
        ({"on_moving_part": np.zeros(6)}, "boolean"),
        ({"metadata": {"format_version": 99}}, "format_version"),
    ],
)
def test_malformed_files_rejected(tmp_path: Path, changes: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        CandidateSet.load(_rewrite(tmp_path, **changes))


def test_save_rejects_wrong_suffix(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"\.npz"):
        _tiny_set().save(tmp_path / "c.txt")
