"""The fcl collision scene: obstacles, self-collision, the piece in hand, and sound path checks."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from world_model.robot.collision_scene import CollisionScene, robot_primitives
from world_model.robot.kinematics import M0609Kinematics

KIN = M0609Kinematics()
SCENE = CollisionScene(KIN)
HOME = np.deg2rad([0, 0, 90, 0, 90, 0])


def test_urdf_primitives_cover_arm_gripper_and_camera():
    links = {p.link for p in robot_primitives()}
    assert {"base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "rg2_body",
            "rg2_finger_left", "rg2_finger_right", "camera_link"} <= links


def test_home_is_free_and_reaching_into_the_table_is_not():
    SCENE.set_cell_contents()
    SCENE.set_held(None)
    assert not SCENE.in_collision(HOME, 0.02)
    contacts = SCENE.inspect(np.deg2rad([0, 100, 40, 0, 0, 0]))[0]
    assert any(c.other == "table" for c in contacts)


def test_folding_the_gripper_onto_the_forearm_is_a_self_collision():
    contacts = SCENE.inspect(np.deg2rad([0, 0, 90, 0, 160, 0]), 0.02)[0]
    assert any(c.other in ("rg2_body", "link_6", "camera_link", "rg2_finger_left", "rg2_finger_right")
               and c.part.startswith("link_") for c in contacts)


def test_table_cubes_assembly_and_held_piece_are_obstacles():
    tcp = KIN.fk(HOME)[:3, 3]
    cube_under_tcp = tcp - np.array([0, 0, 0.0])
    SCENE.set_cell_contents({"p": [cube_under_tcp]}, [])
    SCENE.set_held(None)
    assert any(c.other.startswith("piece:p") for c in SCENE.inspect(HOME, 0.0)[0])  # closed fingers in the cube
    assert not any(c.other.startswith("piece:p") for c in SCENE.inspect(HOME, 0.03)[0])  # open around it
    SCENE.set_cell_contents({}, [tcp - np.array([0, 0, 0.025])])  # a placed cube right below the held one
    SCENE.set_held([np.zeros(3)])
    assert not SCENE.in_collision(HOME, 0.0125)  # face contact is not a collision
    SCENE.set_cell_contents({}, [tcp - np.array([0, 0, 0.02])])  # 5 mm interpenetration
    assert any(c.part == "held" for c in SCENE.inspect(HOME, 0.0125)[0])
    SCENE.set_cell_contents()
    SCENE.set_held(None)


joint = st.floats(-2.5, 2.5)


@settings(max_examples=25)
@given(st.lists(joint, min_size=6, max_size=6), st.lists(joint, min_size=6, max_size=6))
def test_path_check_is_sound_against_dense_sampling(a, b):
    # Whatever dense 0.25 deg sampling finds, the coarse-to-fine check must find too.
    qa, qb = np.array(a), np.array(b)
    SCENE.set_cell_contents()
    SCENE.set_held(None)
    n = int(math.ceil(np.max(np.abs(qb - qa)) / math.radians(0.25))) + 1
    dense_hit = any(SCENE.in_collision(q, 0.02) for q in np.linspace(qa, qb, min(n, 400)))
    check = SCENE.check_joint_path([qa, qb], 0.02)
    if dense_hit:
        assert not check.free
    assert check.checks <= n + 1


def test_sweep_radii_bound_every_primitive_corner():
    # Soundness of the certified path checks: each moving primitive's corners lie within the radius the
    # scene uses for every joint before it.
    rng = np.random.default_rng(4)
    order = {"link_1": 1, "link_2": 2, "link_3": 3, "link_4": 4, "link_5": 5, "link_6": 6, "rg2_body": 6,
             "rg2_finger_left": 6, "rg2_finger_right": 6, "camera_link": 6}
    SCENE.set_cell_contents()
    SCENE.set_held(None)
    for _ in range(40):
        q = rng.uniform(-3, 3, 6)
        prim, _ = SCENE.part_poses(q, 0.055)
        radii = SCENE.sweep_radii(KIN.frame_poses_batch(q, SCENE._frames + ("tcp",), 0.055))[0]
        frames = KIN.frame_poses(q, tuple(f"link_{i}" for i in range(1, 7)))
        for p, pose in zip(SCENE.primitives, prim, strict=True):
            if p.link == "base_link":
                continue
            h = p.half_extents_local()
            corners = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            world = corners @ pose[:3, :3].T + pose[:3, 3]
            for j in range(order[p.link]):
                origin = frames[j][:3, 3]
                assert np.max(np.linalg.norm(world - origin, axis=1)) <= radii[j] + 1e-9, (p.link, j)


def test_yawed_table_piece_is_a_rotated_obstacle():
    from world_model.robot.collision_scene import CubeSet
    from world_model.robot.posx import rot_z

    tcp = KIN.fk(HOME)[:3, 3]
    # A cube 35 mm beside the TCP along the closing axis: clear of the closed finger (outer face 22.5 mm)
    # when axis-aligned (near face at 23 mm), but turned by 45 deg its corner reaches back to 18 mm.
    centre = tcp + KIN.fk(HOME)[:3, 0] * 0.035
    SCENE.set_held(None)
    SCENE.set_cell_contents({"p": CubeSet(np.array([centre]), np.eye(3))}, [])
    assert not SCENE.in_collision(HOME, 0.0125)
    SCENE.set_cell_contents({"p": CubeSet(np.array([centre]), rot_z(np.pi / 4))}, [])
    assert any(c.other.startswith("piece:p") for c in SCENE.inspect(HOME, 0.0125)[0])
    SCENE.set_cell_contents()
