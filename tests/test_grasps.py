"""Grasp pipeline: Panda hand geometry, surface sampling, GPG local frames, the sampler and point-cloud input."""

from __future__ import annotations

import builtins
import math

import fcl
import numpy as np
import pytest
import trimesh
from trimesh.collision import CollisionManager

from grasp_affordance.bench.grasps import lever_scene, run_grasp_benchmark
from grasp_affordance.errors import InputError
from grasp_affordance.grasps import (
    JAW_FLIP,
    MISSING_OPEN3D,
    Grasps,
    GraspSamplerConfig,
    HandCollisionChecker,
    estimate_local_frames,
    gpg_to_site,
    hand_orientations,
    load_panda_hand,
    load_point_cloud,
    sample_grasps,
    sample_grasps_from_points,
    sample_surface,
    voxel_downsample,
)
from grasp_affordance.models.geometry import GeomMesh

TABLE_TOP_Z = 0.0


def _bar(axis: np.ndarray, length: float = 0.3, radius: float = 0.01) -> trimesh.Trimesh:
    """Cylinder through the origin along ``axis``."""
    bar = trimesh.creation.cylinder(radius=radius, height=length, sections=48)
    bar.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis))
    return bar


def _table() -> GeomMesh:
    slab = trimesh.creation.box((1.0, 1.0, 0.05))
    slab.apply_translation([0.0, 0.0, TABLE_TOP_Z - 0.025])
    return GeomMesh("table_collision", "table", False, slab, kind="table")


def _handle_on_table() -> list[GeomMesh]:
    post = trimesh.creation.box((0.03, 0.03, 0.12))
    post.apply_translation([0.0, 0.0, TABLE_TOP_Z + 0.06])
    return [GeomMesh("Handle_post", "Handle_root", False, post), _table()]


def _hand_meshes() -> list[trimesh.Trimesh]:
    return [trimesh.Trimesh(p.vertices, p.faces, process=False) for p in load_panda_hand().parts]


def _independent_collisions(T_world_site: np.ndarray, obstacles: list[trimesh.Trimesh]) -> np.ndarray:
    """trimesh's own FCL managers: convex meshes become solid fcl.Convex shapes, unlike the sampler's BVHs."""
    world = CollisionManager()
    for i, m in enumerate(obstacles):
        world.add_object(f"obstacle{i}", m)
    hand = CollisionManager()
    parts = _hand_meshes()
    for i, m in enumerate(parts):
        hand.add_object(f"part{i}", m)
    hits = np.zeros(len(T_world_site), dtype=bool)
    for q, T in enumerate(T_world_site):
        for i in range(len(parts)):
            hand.set_transform(f"part{i}", T)
        hits[q] = world.in_collision_other(hand)
    return hits


def _points_in_site(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) expressed in each grip-site frame, shape (Q, N, 3)."""
    return np.einsum("qji,qnj->qni", T[:, :3, :3], points[None] - T[:, None, :3, 3])


# --- hand ------------------------------------------------------------------------------------------------


def test_hand_constants_come_out_of_the_robosuite_model() -> None:
    hand = load_panda_hand()
    names = [p.name for p in hand.parts]
    assert (
        len(names) == 5 and sum("pad" in n for n in names) == 2 and any("hand_collision" in n for n in names)
    )
    assert hand.palm_z_m == pytest.approx(-0.031, abs=1e-3)
    assert hand.tip_z_m == pytest.approx(0.0092, abs=1e-3)
    assert hand.max_aperture_m == pytest.approx(0.0798, abs=1e-3)
    assert hand.finger_half_width_m == pytest.approx(0.0105, abs=1e-3)
    assert hand.tip_z_m - hand.palm_z_m == pytest.approx(GraspSamplerConfig().hand_depth_m, abs=1e-3)
    assert load_panda_hand() is hand  # cached: the BVHs are built once


def test_hand_parts_are_closed_convex_and_contain_their_centres() -> None:
    for part in load_panda_hand().parts:
        mesh = trimesh.Trimesh(part.vertices, part.faces, process=False)
        assert mesh.is_watertight and mesh.volume > 0
        centre = part.vertices.mean(axis=0)
        assert part.contains(centre[None])[0]
        far = centre + np.array([0.0, 0.0, 1.0])
        assert not part.contains(far[None])[0]


def test_gpg_to_site_puts_the_palm_face_through_the_gpg_base_point() -> None:
    hand = load_panda_hand()
    rng = np.random.default_rng(3)
    R = np.stack([trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3] for _ in range(5)])
    palm = rng.normal(size=(5, 3))
    T = gpg_to_site(palm, R, hand)
    assert np.allclose(np.linalg.det(T[:, :3, :3]), 1.0)
    assert np.allclose(T[:, :3, 2], R[:, :, 0])  # site z = GPG approach
    assert np.allclose(T[:, :3, 0], R[:, :, 1])  # site x = GPG closing direction
    in_site = np.einsum("qji,qj->qi", T[:, :3, :3], palm - T[:, :3, 3])
    assert np.allclose(in_site, [0.0, 0.0, hand.palm_z_m])


def test_checker_finds_enclosed_geometry_that_triangle_tests_miss() -> None:
    hand = load_panda_hand()
    block = trimesh.creation.box((2.0, 2.0, 2.0))  # the whole hand sits inside it
    speck = trimesh.creation.box((0.004, 0.004, 0.004))  # wholly inside the hand body
    speck.apply_translation([0.0, 0.0, -0.07])
    T = np.eye(4)[None]
    for obstacle in (block, speck):
        bvh = fcl.BVHModel()
        bvh.beginModel(len(obstacle.vertices), len(obstacle.faces))
        bvh.addSubModel(obstacle.vertices, obstacle.faces.astype(np.int32))
        bvh.endModel()
        request = fcl.CollisionRequest()
        triangle_hits = [
            fcl.collide(
                fcl.CollisionObject(p.fcl_model), fcl.CollisionObject(bvh), request, fcl.CollisionResult()
            )
            for p in hand.parts
        ]
        assert not any(triangle_hits)
        assert HandCollisionChecker(hand, [obstacle]).collides(T)[0]
    with pytest.raises(InputError):
        HandCollisionChecker(hand, [])


def test_checker_agrees_with_trimesh_on_random_poses() -> None:
    hand = load_panda_hand()
    scene = [g.mesh for g in lever_scene()]
    rng = np.random.default_rng(7)
    T = np.tile(np.eye(4), (150, 1, 1))
    for q in range(150):
        T[q, :3, :3] = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    T[:, :3, 3] = rng.uniform([-0.2, -0.15, 0.03], [0.2, 0.15, 0.3], size=(150, 3))
    ours = HandCollisionChecker(hand, scene).collides(T)
    theirs = _independent_collisions(T, scene)
    assert 10 < theirs.sum() < 140  # the poses test both outcomes
    # trimesh collides convex meshes as solids (GJK), so it sees enclosed parts too: the answers must agree.
    assert np.array_equal(ours, theirs)


# --- surface and local frames ----------------------------------------------------------------------------


def test_surface_samples_are_uniform_by_area_with_face_normals() -> None:
    small = trimesh.creation.box((0.1, 0.1, 0.1))
    big = trimesh.creation.box((0.2, 0.2, 0.2))
    big.apply_translation([1.0, 0.0, 0.0])
    meshes = [GeomMesh("small", "a", False, small), GeomMesh("big", "b", True, big), _table()]
    cloud = sample_surface(meshes, 0.005, np.random.default_rng(0))
    assert len(cloud) == math.ceil((small.area + big.area) / 0.005**2)
    assert cloud.geom_names == ("small", "big") and cloud.geom_moving == (False, True)
    share_big = np.mean(cloud.geom_index == 1)
    assert share_big == pytest.approx(0.8, abs=0.02)
    assert np.allclose(np.linalg.norm(cloud.normals, axis=1), 1.0)
    # On a box every sample sits on the face its normal names: that coordinate is at the half extent.
    on_small = cloud.geom_index == 0
    p, n = cloud.points[on_small], cloud.normals[on_small]
    assert np.allclose(np.einsum("pi,pi->p", p, n), 0.05, atol=1e-9)
    inside_out = trimesh.Trimesh(small.vertices, small.faces[:, ::-1])
    flipped = sample_surface([GeomMesh("inv", "i", False, inside_out)], 0.01, np.random.default_rng(0))
    assert np.allclose(np.einsum("pi,pi->p", flipped.points, flipped.normals), 0.05, atol=1e-9)
    thin = voxel_downsample(cloud, 0.02)
    keys = np.floor(thin.points / 0.02).astype(int)
    assert len(np.unique(keys, axis=0)) == len(thin) < len(cloud)


def test_local_frame_recovers_a_bar_axis() -> None:
    axis = np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5])
    cloud = sample_surface([GeomMesh("bar", "bar", True, _bar(axis))], 0.002, np.random.default_rng(1))
    along = cloud.points @ axis
    seeds = np.flatnonzero(np.abs(along) < 0.12)[:200]
    frames = estimate_local_frames(cloud.points, cloud.normals, seeds, 0.01)
    assert np.min(np.abs(frames.axis @ axis)) > 0.99
    radial = cloud.points[seeds] - np.outer(along[seeds], axis)
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.min(np.einsum("si,si->s", frames.normal, radial)) > 0.95  # outward; averaged over 1 cm
    with pytest.raises(InputError):
        estimate_local_frames(cloud.points, cloud.normals, np.zeros(0, dtype=np.int64), 0.01)
    with pytest.raises(InputError):
        estimate_local_frames(cloud.points, cloud.normals, np.array([len(cloud)]), 0.01)
    R = frames.rotation
    assert np.allclose(np.swapaxes(R, 1, 2) @ R, np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(R), 1.0)


def test_hand_orientations_turn_about_the_hand_axis() -> None:
    axis = np.array([0.0, 0.0, 1.0])
    cloud = sample_surface([GeomMesh("bar", "bar", True, _bar(axis))], 0.002, np.random.default_rng(2))
    seeds = np.flatnonzero(np.abs(cloud.points[:, 2]) < 0.1)[:10]
    frames = estimate_local_frames(cloud.points, cloud.normals, seeds, 0.01)
    H = hand_orientations(frames, 8)
    assert H.shape == (10, 8, 3, 3)
    assert np.allclose(np.linalg.det(H), 1.0)
    assert np.allclose(H[:, :, :, 2], -frames.axis[:, None, :])  # one hand axis for every θ
    theta0 = 4  # linspace(-pi/2, pi/2, 9)[:-1][4] == 0
    assert np.allclose(H[:, theta0, :, 0], -frames.normal)  # approach into the surface
    cos = np.einsum("ski,si->sk", H[:, :, :, 0], -frames.normal)
    assert np.allclose(cos, np.cos(np.linspace(-np.pi / 2, np.pi / 2, 9)[:-1]))


# --- sampler ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bar_grasps() -> tuple[trimesh.Trimesh, Grasps]:
    bar = _bar(np.array([1.0, 0.0, 0.0]))
    grasps = sample_grasps(
        [GeomMesh("Bar", "BarBody", True, bar)], GraspSamplerConfig(num_samples=40), np.random.default_rng(0)
    )
    return bar, grasps


def test_bar_grasps_are_collision_free_and_close_on_the_bar(
    bar_grasps: tuple[trimesh.Trimesh, Grasps],
) -> None:
    bar, g = bar_grasps
    hand = load_panda_hand()
    assert len(g) > 50
    T = g.T_world_grasp
    assert not _independent_collisions(T, [bar]).any()
    assert np.allclose(np.swapaxes(T[:, :3, :3], 1, 2) @ T[:, :3, :3], np.eye(3), atol=1e-9)
    surface, _ = trimesh.sample.sample_surface(bar, 20000, seed=5)
    local = _points_in_site(T, np.asarray(surface))
    between = (
        (np.abs(local[..., 0]) < hand.max_aperture_m / 2)
        & (np.abs(local[..., 1]) < hand.finger_half_width_m)
        & (local[..., 2] > hand.palm_z_m)
        & (local[..., 2] < hand.tip_z_m)
    )
    assert np.all(between.sum(axis=1) > 0)
    # Approach points into the bar: the nearest point of the bar's axis segment lies ahead of the palm face.
    palm = T[:, :3, 3] + hand.palm_z_m * T[:, :3, 2]
    nearest = np.stack([np.clip(palm[:, 0], -0.15, 0.15), np.zeros(len(T)), np.zeros(len(T))], axis=1)
    assert np.all(np.einsum("qi,qi->q", T[:, :3, 2], nearest - palm) > 0.002)
    assert np.all(g.geom == "Bar") and np.all(g.body == "BarBody") and np.all(g.on_moving_part)
    assert np.all(g.width_m <= 0.08) and np.median(g.width_m) == pytest.approx(0.02, abs=5e-4)
    assert np.all(g.n_closing_points >= 1)
    assert np.mean(g.antipodal == 2) > 0.5


def test_max_bite_keeps_the_palm_off_a_thin_bar(bar_grasps: tuple[trimesh.Trimesh, Grasps]) -> None:
    bar, deep = bar_grasps
    shallow = sample_grasps(
        [GeomMesh("Bar", "BarBody", True, bar)],
        GraspSamplerConfig(num_samples=40, max_bite_m=0.022),
        np.random.default_rng(0),
    )
    palm_z = load_panda_hand().palm_z_m

    def palm_to_axis(g: Grasps) -> float:
        T = g.T_world_grasp
        palm = T[:, :3, 3] + palm_z * T[:, :3, 2]
        nearest = np.stack([np.clip(palm[:, 0], -0.15, 0.15), np.zeros(len(T)), np.zeros(len(T))], axis=1)
        return float(np.median(np.einsum("qi,qi->q", T[:, :3, 2], nearest - palm)))

    # GPD deepens until the palm or a finger meets the bar (the palm face can reach the seed); capped at a
    # bite of 2.2 cm the palm stays at least 1.8 cm behind the seed, 2.8 cm before the axis at θ = 0.
    assert palm_to_axis(deep) < 0.016
    assert palm_to_axis(shallow) > 0.025


def test_jaw_flip_pairs_share_position_and_differ_by_half_a_turn(
    bar_grasps: tuple[trimesh.Trimesh, Grasps],
) -> None:
    _, g = bar_grasps
    pairs = 0
    for h in np.unique(g.hand_index):
        rows = np.flatnonzero(g.hand_index == h)
        if len(rows) == 2:
            a, b = rows if not g.jaw_flipped[rows[0]] else rows[::-1]
            assert g.jaw_flipped[b] and not g.jaw_flipped[a]
            assert np.allclose(g.T_world_grasp[b], g.T_world_grasp[a] @ JAW_FLIP)
            pairs += 1
    assert pairs > 10
    assert g.stats.n_poses_checked == 2 * g.stats.n_hands
    assert g.stats.n_collision_free == len(g)


def test_grasps_on_a_table_mounted_handle_never_enter_the_table() -> None:
    scene = _handle_on_table()
    g = sample_grasps(scene, GraspSamplerConfig(num_samples=40), np.random.default_rng(4))
    assert len(g) > 20
    parts = np.concatenate([p.vertices for p in load_panda_hand().parts])
    world = np.einsum("qij,vj->qvi", g.T_world_grasp[:, :3, :3], parts) + g.T_world_grasp[:, None, :3, 3]
    assert world[..., 2].min() > TABLE_TOP_Z
    assert not _independent_collisions(g.T_world_grasp, [m.mesh for m in scene]).any()
    unchecked = sample_grasps(
        scene, GraspSamplerConfig(num_samples=40, check_collisions=False), np.random.default_rng(4)
    )
    assert len(unchecked) > len(g)  # the exact check did reject proposals here


def test_lever_grasps_cover_fixed_and_moving_parts() -> None:
    g = sample_grasps(lever_scene(), GraspSamplerConfig(num_samples=60), np.random.default_rng(0))
    assert g.on_moving_part.any() and (~g.on_moving_part).any()
    assert set(g.body[g.on_moving_part]) == {"Lever_lever"}
    assert set(g.geom) <= {"Lever_base", "Lever_post_left", "Lever_post_right", "Lever_bar"}


def test_sampling_is_deterministic_given_the_seed() -> None:
    scene = _handle_on_table()
    cfg = GraspSamplerConfig(num_samples=15)
    a = sample_grasps(scene, cfg, np.random.default_rng(11))
    b = sample_grasps(scene, cfg, np.random.default_rng(11))
    c = sample_grasps(scene, cfg, np.random.default_rng(12))
    assert np.array_equal(a.T_world_grasp, b.T_world_grasp) and np.array_equal(a.geom, b.geom)
    assert a.stats == b.stats
    assert a.T_world_grasp.shape != c.T_world_grasp.shape or not np.array_equal(
        a.T_world_grasp, c.T_world_grasp
    )
    sub = a.subset(np.arange(3))
    assert len(sub) == 3 and np.array_equal(sub.T_world_grasp, a.T_world_grasp[:3])


def test_bad_scene_inputs_raise_input_error() -> None:
    cfg = GraspSamplerConfig(num_samples=5)
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="no geom of kind 'object'"):
        sample_grasps([_table()], cfg, rng)
    with pytest.raises(InputError, match="empty mesh"):
        sample_grasps([GeomMesh("void", "v", False, trimesh.Trimesh())], cfg, rng)
    with pytest.raises(InputError, match="kind"):
        sample_grasps([GeomMesh("odd", "o", False, _bar(np.array([1.0, 0, 0])), kind="shelf")], cfg, rng)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"num_samples": 0},
        {"num_orientations": 0},
        {"nn_radius_m": 0.0},
        {"hand_depth_m": -0.04},
        {"finger_width_m": 0.07},
        {"init_bite_m": 0.05},
        {"voxel_m": 0.0},
        {"friction_cone_rad": 2.0},
        {"max_aperture_m": float("nan")},
        {"max_bite_m": 0.005},
        {"max_bite_m": 0.05},
    ],
)
def test_bad_config_raises_input_error(kwargs: dict[str, float]) -> None:
    with pytest.raises(InputError):
        GraspSamplerConfig(**kwargs)  # type: ignore[arg-type]


# --- point clouds ----------------------------------------------------------------------------------------


def test_point_cloud_grasps_keep_points_out_of_the_hand_and_clear_the_table() -> None:
    post = trimesh.creation.cylinder(radius=0.012, height=0.12, sections=48)
    post.apply_translation([0.0, 0.0, TABLE_TOP_Z + 0.06])
    pts, faces = trimesh.sample.sample_surface(post, 4000, seed=2)
    normals = post.face_normals[faces]
    g = sample_grasps_from_points(
        pts, normals, GraspSamplerConfig(num_samples=30), np.random.default_rng(0), _table()
    )
    assert len(g) > 10 and set(g.geom) == {""} and not g.on_moving_part.any()
    for part in _hand_meshes():
        for T in g.T_world_grasp[::5]:
            local = (np.asarray(pts) - T[:3, 3]) @ T[:3, :3]
            assert not part.contains(local).any()
    parts = np.concatenate([p.vertices for p in load_panda_hand().parts])
    world = np.einsum("qij,vj->qvi", g.T_world_grasp[:, :3, :3], parts) + g.T_world_grasp[:, None, :3, 3]
    assert world[..., 2].min() > TABLE_TOP_Z
    with pytest.raises(InputError):
        sample_grasps_from_points(pts, normals[:-1], GraspSamplerConfig(), np.random.default_rng(0))


def _write_ascii_ply(path, points: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    header = f"ply\nformat ascii 1.0\nelement vertex {len(points)}\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    path.write_text(header + "\n".join(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in points) + "\n")


def test_load_point_cloud_estimates_outward_normals(tmp_path) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("open3d")
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    centre = np.array([0.3, -0.1, 0.2])
    points = np.asarray(sphere.vertices) + centre
    path = tmp_path / "ball.ply"
    _write_ascii_ply(path, points)
    cloud = load_point_cloud(path, normal_radius_m=0.015)
    assert cloud.points.shape == points.shape
    assert np.allclose(np.linalg.norm(cloud.normals, axis=1), 1.0)
    radial = (cloud.points - centre) / np.linalg.norm(cloud.points - centre, axis=1, keepdims=True)
    assert np.min(np.einsum("pi,pi->p", cloud.normals, radial)) > 0.95
    inward = load_point_cloud(path, normal_radius_m=0.015, viewpoint=centre)
    assert np.max(np.einsum("pi,pi->p", inward.normals, radial)) < -0.95


@pytest.mark.parametrize("failure", [ImportError, OSError])
def test_missing_open3d_gives_the_install_hint(tmp_path, monkeypatch, failure) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "cloud.pcd"
    path.write_text("not read")
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):  # type: ignore[no-untyped-def]
        if name == "open3d" or name.startswith("open3d."):
            raise failure("libusb-1.0.so.0: cannot open shared object file")
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(__import__("sys").modules, "open3d", raising=False)
    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(InputError) as err:
        load_point_cloud(path)
    assert str(err.value) == MISSING_OPEN3D


def test_load_point_cloud_rejects_bad_paths(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="end in"):
        load_point_cloud(tmp_path / "cloud.xyz")
    with pytest.raises(InputError, match="does not exist"):
        load_point_cloud(tmp_path / "missing.ply")


# --- benchmark -------------------------------------------------------------------------------------------


def test_grasp_benchmark_smoke() -> None:
    result = run_grasp_benchmark(seed=0, num_samples=20)
    assert result.n_grasps > 0 and result.n_poses_checked == 2 * result.n_hands
    assert result.samples_per_s > 0 and result.poses_checked_per_s > 0
    assert len(result.format()) == 4 and result.as_dict()["seed"] == 0
