"""Scene objects, arena, tactile gripper and the offline MuJoCo scene (layer 1)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from grasp_affordance.errors import InputError
from grasp_affordance.models import (
    GRIP_SITE_NAME,
    OBJECT_NAMES,
    ConvexDecompositionConfig,
    DoorObject,
    LeverObject,
    MeshObject,
    MJCFObject,
    Scene,
    Table,
    build_scene,
    geom_trimesh,
    get_object,
    robot_contacts,
)

HOME_QPOS = np.array([0, np.pi / 16, 0, -np.pi / 2 - np.pi / 3, 0, np.pi - 0.2, np.pi / 4])
SMALL_VHACD = ConvexDecompositionConfig(max_convex_hulls=6, resolution=5000)

# (geom, centre [m], full extent along world x, y, z [m]) at joint position 0, from the task spec §2.
SPEC_GEOMS = {
    "door": [
        ("Door_r_frame", (-0.455, -0.35, 1.1), (0.06, 0.06, 0.6)),
        ("Door_l_frame", (0.055, -0.35, 1.1), (0.06, 0.06, 0.6)),
        ("Door_panel", (-0.20, -0.35, 1.10), (0.44, 0.04, 0.58)),
        ("Door_handle_base", (-0.025, -0.2875, 1.075), (0.05, 0.125, 0.05)),
        ("Door_handle", (-0.10, -0.25, 1.075), (0.15, 0.03, 0.04)),
        ("table_collision", (-0.2, -0.35, 0.775), (0.8, 0.3, 0.05)),
    ],
    "lever": [
        ("Lever_base", (-0.6, -0.5, 1.25), (0.2, 0.2, 0.1)),
        ("Lever_support1", (-0.6, -0.54, 1.325), (0.15, 0.05, 0.05)),
        ("Lever_support2", (-0.6, -0.46, 1.325), (0.15, 0.05, 0.05)),
        ("Lever_pivot", (-0.525, -0.5, 1.325), (0.15, 0.03, 0.03)),
        ("Lever_lever", (-0.375, -0.5, 1.325), (0.15, 0.03, 0.03)),
        ("table_collision", (-0.6, -0.5, 0.975), (0.8, 0.3, 0.05)),
    ],
    "slide": [
        ("Slide_base", (-0.5, -0.5, 0.8125), (0.4, 0.1, 0.025)),
        ("Slide_rail1", (-0.5, -0.5375, 0.8425), (0.4, 0.025, 0.025)),
        ("Slide_rail2", (-0.5, -0.4625, 0.8425), (0.4, 0.025, 0.025)),
        ("Slide_slider", (-0.40, -0.50, 0.8575), (0.1, 0.0496, 0.025)),
        ("Slide_grip", (-0.40, -0.50, 0.8975), (0.02, 0.02, 0.06)),
        ("table_collision", (-0.6, -0.5, 0.475), (0.8, 0.3, 0.05)),
    ],
}
SPEC_MOVING = {
    "door": {"Door_panel", "Door_handle_base", "Door_handle"},
    "lever": {"Lever_pivot", "Lever_lever"},
    "slide": {"Slide_slider", "Slide_grip"},
}
# (handle site, joint anchor, joint axis, range, damping, frictionloss, moving mass [kg]) from the spec.
SPEC_JOINTS = {
    "door": ((-0.15, -0.25, 1.075), (-0.455, -0.35, 1.1), (0, 0, 1), (0.0, 0.4), 0.1, 0.0, 2.534),
    "lever": ((-0.35, -0.5, 1.325), (-0.6, -0.5, 1.325), (0, -1, 0), (0.0, 1.75), 0.0, 0.0, 0.241),
    "slide": ((-0.40, -0.50, 0.9075), None, (-1, 0, 0), (0.0, 0.4), 1.0, 0.0, 0.148),
}


@pytest.fixture(scope="module", params=OBJECT_NAMES)
def scene(request: pytest.FixtureRequest) -> Scene:
    return build_scene(get_object(request.param))


def test_builtin_scene_steps_one_second_without_warnings(scene: Scene) -> None:
    model, data = scene.model, scene.data
    mujoco.mj_resetData(model, data)
    data.qpos[scene.arm_qpos_adr] = HOME_QPOS
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_forward(model, data)
        # Gravity compensation keeps the arm at home so the step exercises contacts of a resting scene.
        data.qfrc_applied[scene.arm_dof_adr] = data.qfrc_bias[scene.arm_dof_adr]
        mujoco.mj_step(model, data)
    assert sum(w.number for w in data.warning) == 0
    assert np.all(np.isfinite(data.qpos))
    assert abs(data.qpos[scene.object_qpos_adr]) < 0.01


def test_robot_base_and_grip_site(scene: Scene) -> None:
    assert np.allclose(scene.data.body("robot0_link0").xpos, (-0.56, 0.0, 0.912), atol=1e-6)
    assert scene.model.site(GRIP_SITE_NAME).id == scene.grip_site_id
    assert np.allclose(scene.T_world_grip()[:3, 3], scene.data.site_xpos[scene.grip_site_id])


@pytest.mark.parametrize("name", OBJECT_NAMES)
def test_geom_world_boxes_match_spec(name: str) -> None:
    meshes = {g.name: g for g in get_object(name).collision_meshes()}
    assert set(meshes) == {n for n, _, _ in SPEC_GEOMS[name]}
    for geom, centre, extent in SPEC_GEOMS[name]:
        lo, hi = meshes[geom].mesh.bounds
        assert np.allclose((lo + hi) / 2, centre, atol=1e-3), geom
        assert np.allclose(hi - lo, extent, atol=1e-3), geom


@pytest.mark.parametrize("name", OBJECT_NAMES)
def test_collision_meshes_flag_moving_fixed_and_table(name: str) -> None:
    meshes = get_object(name).collision_meshes()
    assert {g.name for g in meshes if g.moving} == SPEC_MOVING[name]
    assert [g.name for g in meshes if g.kind == "table"] == ["table_collision"]
    assert any(not g.moving and g.kind == "object" for g in meshes)
    for g in meshes:
        assert g.mesh.is_watertight and g.mesh.volume > 0


@pytest.mark.parametrize("name", OBJECT_NAMES)
def test_joint_and_handle_match_spec(name: str) -> None:
    obj = get_object(name)
    model, data = obj.compile()
    site, anchor, axis, limits, damping, frictionloss, mass = SPEC_JOINTS[name]
    joint = model.joint(obj.joint_name)
    assert np.allclose(data.site(obj.handle_site_name).xpos, site, atol=1e-3)
    assert np.allclose(data.xaxis[joint.id], axis, atol=1e-3)
    if anchor is not None:
        assert np.allclose(data.xanchor[joint.id], anchor, atol=1e-3)
    assert np.allclose(joint.range, limits) and obj.joint_range == limits
    assert joint.damping[0] == pytest.approx(damping) and joint.frictionloss[0] == pytest.approx(frictionloss)
    assert joint.armature[0] == 0.0
    assert model.body_subtreemass[model.body(obj.moving_body_name).id] == pytest.approx(mass, abs=2e-3)


def test_tactile_gripper_sites_and_force_sensors(scene: Scene) -> None:
    model = scene.model
    for side, tip, dy in (("left", "finger_joint1_tip", -0.015), ("right", "finger_joint2_tip", 0.015)):
        site = model.site(f"gripper0_right_{side}_tip_site")
        assert model.body(int(site.bodyid[0])).name == f"gripper0_right_{tip}"
        assert np.allclose(site.pos, (0.01, dy, -0.015))
        assert np.allclose(np.abs(site.quat), (0, 0, 0, 1))
        sensor = model.sensor(f"gripper0_right_{side}_tip_force")
        assert sensor.type[0] == mujoco.mjtSensor.mjSENS_FORCE and sensor.objid[0] == site.id


def test_robot_contacts_home_is_free_and_collisions_are_found() -> None:
    door = build_scene(get_object("door"))
    assert robot_contacts(door, HOME_QPOS) == []
    hits = robot_contacts(door, [-1.0, 1.2, 0, -1.0, 0, 2.0, 0.78])
    assert hits and {c.other_kind for c in hits} == {"object"} and all(c.depth_m > 1e-3 for c in hits)
    lever = build_scene(get_object("lever"))
    hits = robot_contacts(lever, [-1.2, 0.3, 0, -2.5, 0, 2.8, 0.78])
    assert hits and {c.other_geom for c in hits} == {"table_collision"}
    assert all(c.robot_geom.startswith("gripper0_right_finger") for c in hits)


def test_unknown_object_name_lists_known_names() -> None:
    with pytest.raises(InputError, match="door, lever, slide"):
        get_object("drawer")


def test_bad_table_and_pose_raise_input_error() -> None:
    with pytest.raises(InputError):
        Table(top_center_world=(0, 0, 0.8), full_size_m=(0.8, -0.3, 0.05))
    with pytest.raises(InputError):
        Table(top_center_world=(0, np.nan, 0.8))
    with pytest.raises(InputError):
        DoorObject(position=(0.0, 0.0, np.inf))
    with pytest.raises(InputError):
        LeverObject(quat_wxyz=(0.0, 0.0, 0.0, 0.0))


def test_geom_trimesh_primitives_have_analytic_volumes() -> None:
    xml = """<mujoco><worldbody><body pos="0.1 0.2 0.3" euler="0.3 0.2 0.1">
      <geom name="box" type="box" size="0.1 0.2 0.3"/>
      <geom name="cyl" type="cylinder" size="0.05 0.2" pos="1 0 0"/>
      <geom name="cap" type="capsule" size="0.05 0.2" pos="2 0 0"/>
      <geom name="sph" type="sphere" size="0.07" pos="3 0 0"/>
    </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    r, h = 0.05, 0.4
    expected = {
        "box": 0.2 * 0.4 * 0.6,
        "cyl": np.pi * r**2 * h,
        "cap": np.pi * r**2 * h + 4 / 3 * np.pi * r**3,
        "sph": 4 / 3 * np.pi * 0.07**3,
    }
    for name, volume in expected.items():
        g = model.geom(name).id
        mesh = geom_trimesh(model, data, g)
        assert mesh.volume == pytest.approx(volume, rel=0.02), name
        assert np.allclose(
            mesh.bounds.mean(axis=0) if name == "box" else mesh.centroid, data.geom_xpos[g], atol=1e-9
        )


def test_mesh_object_nonconvex_mesh_is_decomposed_and_cached(tmp_path: Path) -> None:
    path = tmp_path / "mug.stl"
    trimesh.creation.annulus(r_min=0.03, r_max=0.04, height=0.08, sections=16).export(path)
    table = Table(top_center_world=(-0.2, -0.35, 0.8))

    def load() -> MeshObject:
        return MeshObject.from_file(
            path,
            (-0.2, -0.35, 0.84),
            (1, 0, 0, 0),
            table,
            name="Mug",
            decomposition=SMALL_VHACD,
            cache_dir=tmp_path / "cache",
        )

    obj = load()
    assert obj.n_convex_parts > 1 and obj.joint_name is None
    stamp = obj.source.stat().st_mtime_ns
    again = load()
    assert again.source == obj.source and again.source.stat().st_mtime_ns == stamp
    model, _ = obj.compile()
    parts = [model.geom(i).name for i in range(model.ngeom) if model.geom(i).name.startswith("Mug_part_")]
    assert len(parts) == obj.n_convex_parts
    meshes = obj.collision_meshes()
    assert [g.name for g in meshes] == ["Mug_mesh", "table_collision"] and not any(g.moving for g in meshes)
    assert np.allclose(meshes[0].mesh.bounds, [[-0.24, -0.39, 0.80], [-0.16, -0.31, 0.88]], atol=1e-6)
    assert build_scene(obj).object_geom_ids.size == obj.n_convex_parts


def test_mesh_object_disconnected_convex_pieces_are_split(tmp_path: Path) -> None:
    a = trimesh.creation.box((0.05, 0.05, 0.05))
    b = trimesh.creation.box((0.05, 0.05, 0.05))
    b.apply_translation((0.1, 0.0, 0.0))
    path = tmp_path / "two.obj"
    trimesh.util.concatenate([a, b]).export(path)
    obj = MeshObject.from_file(path, (0, 0, 1), (1, 0, 0, 0), None, name="Two", cache_dir=tmp_path)
    assert obj.n_convex_parts == 2
    single = tmp_path / "box.ply"
    a.export(single)
    assert MeshObject.from_file(single, (0, 0, 1), (1, 0, 0, 0), None, cache_dir=tmp_path).n_convex_parts == 1


@pytest.mark.parametrize(
    ("filename", "content", "message"),
    [
        ("missing.stl", None, "does not exist"),
        ("mesh.xyz", "1 2 3", "must end in"),
        ("garbage.stl", "\x00\x01 not a mesh", "no faces|could not be read"),
        ("empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n", "non-finite"),
    ],
)
def test_mesh_object_bad_files_raise_input_error(
    tmp_path: Path, filename: str, content: str | None, message: str
) -> None:
    path = tmp_path / filename
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError, match=message):
        MeshObject.from_file(path, (0, 0, 1), (1, 0, 0, 0), None, cache_dir=tmp_path / "cache")


def _mjcf(tmp_path: Path, inner: str) -> Path:
    path = tmp_path / "obj.xml"
    path.write_text(
        f'<mujoco><worldbody><body><body name="object">{inner}</body></body></worldbody></mujoco>'
    )
    return path


HINGED = """<geom name="base" type="box" size="0.05 0.05 0.05"/>
<body name="flap" pos="0 0 0.1"><joint name="pin" type="hinge" axis="1 0 0" range="0 1"/>
<geom name="leaf" type="box" size="0.05 0.01 0.05"/><site name="handle" pos="0 0 0.05"/></body>"""


def test_mjcf_object_with_hinge_has_moving_part(tmp_path: Path) -> None:
    obj = MJCFObject.from_file(_mjcf(tmp_path, HINGED), (0.0, -0.4, 1.0), (1, 0, 0, 0), None, name="Box")
    assert (obj.joint_name, obj.joint_kind, obj.moving_body_name) == ("Box_pin", "hinge", "Box_flap")
    assert obj.handle_site_name == "Box_handle" and obj.joint_range == (0.0, 1.0)
    flags = {g.name: g.moving for g in obj.collision_meshes()}
    assert flags == {"Box_base": False, "Box_leaf": True}


@pytest.mark.parametrize(
    ("inner", "message"),
    [
        ('<freejoint name="f"/><geom type="sphere" size="0.1"/>', "free joint"),
        (HINGED.replace('range="0 1"', ""), "range"),
        (
            HINGED + '<body name="b2"><joint name="j2" type="slide" range="0 1"/><geom size="0.1"/></body>',
            "2 joints",
        ),
        (HINGED.replace('type="hinge"', 'type="ball"'), "not supported"),
        ('<geom type="box" size="0.1 0.1"/>', "does not compile"),
    ],
)
def test_mjcf_object_bad_files_raise_input_error(tmp_path: Path, inner: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        MJCFObject.from_file(_mjcf(tmp_path, inner), (0, 0, 1), (1, 0, 0, 0), None)


def test_mjcf_object_not_robosuite_format_raises_input_error(tmp_path: Path) -> None:
    path = tmp_path / "plain.xml"
    path.write_text('<mujoco><worldbody><body name="x"><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(InputError, match="robosuite object file"):
        MJCFObject.from_file(path, (0, 0, 1), (1, 0, 0, 0), None)
    path.write_text("<mujoco><worldbody>")
    with pytest.raises(InputError, match="not valid XML"):
        MJCFObject.from_file(path, (0, 0, 1), (1, 0, 0, 0), None)
    with pytest.raises(InputError, match="does not exist"):
        MJCFObject.from_file(tmp_path / "none.xml", (0, 0, 1), (1, 0, 0, 0), None)
