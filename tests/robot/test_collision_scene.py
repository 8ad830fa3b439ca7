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


def _widest_collision_deg(qs: np.ndarray, hits: list[bool]) -> float:
    """Span (largest joint motion, deg) of the widest run of consecutive colliding dense samples; -1 if none."""
    step = math.degrees(float(np.max(np.abs(qs[1] - qs[0])))) if len(qs) > 1 else 0.0
    widest, run = -1.0, 0
    for hit in hits:
        run = run + 1 if hit else 0
        if run:
            widest = max(widest, (run - 1) * step)
    return widest


def _assert_path_check_sound(qa: np.ndarray, qb: np.ndarray, finger_half_opening: float, max_samples: int):
    """Whatever dense 0.25 deg sampling of qa -> qb finds in collision at least 1 deg wide, the batched
    coarse-to-fine check must find too; returns the check and the dense sample count."""
    n = int(math.ceil(np.max(np.abs(qb - qa)) / math.radians(0.25))) + 1
    dense = np.linspace(qa, qb, min(n, max_samples))
    widest = _widest_collision_deg(dense, [SCENE.in_collision(q, finger_half_opening) for q in dense])
    check = SCENE.check_joint_path([qa, qb], finger_half_opening)
    if widest >= RESOLUTION_DEG:
        assert not check.free
    return check, n


# The path check promises (docstring, issue 5) that checked configurations are at most 1 deg / 5 mm apart and
# that every interval between them is certified or at that resolution: a contact spanning at least 1 deg of
# joint motion is always found; a grazing contact narrower than that may be missed (hypothesis found one).
RESOLUTION_DEG = 1.0


@settings(max_examples=25)
@given(st.lists(joint, min_size=6, max_size=6), st.lists(joint, min_size=6, max_size=6))
def test_path_check_is_sound_against_dense_sampling(a, b):
    # Every contact at least 1 deg wide that dense 0.25 deg sampling finds, the coarse-to-fine check finds too.
    qa, qb = np.array(a), np.array(b)
    SCENE.set_cell_contents()
    SCENE.set_held(None)
    check, n = _assert_path_check_sound(qa, qb, 0.02, 400)
    # About as many checks as the dense sampling, not more: where the 5 mm bound on a far link's travel is the
    # tighter one, the subdivision can take a few more (377 against 374 samples for 0,0,0,-2,2,0 -> 0,1.5,0,-0.375,1.5,0,
    # found by hypothesis in session 7).
    assert check.checks <= 1.02 * n + 1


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


def test_a_piece_margin_grows_the_table_pieces_only():
    from world_model.robot.collision_scene import CubeSet

    tcp = KIN.fk(HOME)[:3, 3]
    closing = KIN.fk(HOME)[:3, 0]
    SCENE.set_held(None)
    # 35 mm beside the TCP: 0.5 mm clear of the closed finger at no margin, touching it when grown by 2 mm
    # (the margin the pick's descent keeps from estimated neighbours, cube seeds 60005 and 60024).
    SCENE.set_cell_contents({"p": CubeSet(np.array([tcp + closing * 0.035]), np.eye(3))}, [], piece_margin=0.002)
    assert any(c.other.startswith("piece:p") for c in SCENE.inspect(HOME, 0.0125)[0])
    SCENE.set_cell_contents({"p": CubeSet(np.array([tcp + closing * 0.037]), np.eye(3))}, [], piece_margin=0.002)
    assert not SCENE.in_collision(HOME, 0.0125)
    # The assembly's cubes are not grown: a placed piece's neighbours touch it by design.
    SCENE.set_cell_contents({}, [tcp + closing * 0.035], piece_margin=0.002)
    assert not SCENE.in_collision(HOME, 0.0125)
    SCENE.set_cell_contents()


def test_batched_chain_fk_matches_placo():
    rng = np.random.default_rng(7)
    frames = SCENE._frames + ("tcp",)
    qs = rng.uniform(-3.0, 3.0, (100, 6))
    opening = 0.031
    batch = KIN.frame_poses_batch(qs, frames, opening)
    for q, poses in zip(qs, batch, strict=True):
        assert np.max(np.abs(np.array(KIN.frame_poses(q, frames, opening)) - poses)) <= 1e-9


def test_first_contact_agrees_with_inspect_row_by_row():
    rng = np.random.default_rng(3)
    tcp = KIN.fk(HOME)[:3, 3]
    SCENE.set_cell_contents({"p": [tcp + np.array([0.0, 0.0, -0.03])]}, [tcp + np.array([0.06, 0.0, -0.02])])
    SCENE.set_held([np.zeros(3)])
    qs = HOME + rng.normal(0.0, 0.15, (120, 6))
    hits = [SCENE.in_collision(q, 0.0125) for q in qs]
    found = SCENE.first_contact(qs, 0.0125)
    assert any(hits) and not all(hits)
    assert found is not None and found[0] == hits.index(True)
    free = [q for q, h in zip(qs, hits, strict=True) if not h]
    assert SCENE.first_contact(np.array(free), 0.0125) is None
    SCENE.set_cell_contents()
    SCENE.set_held(None)


near_home = st.lists(st.floats(-0.6, 0.6), min_size=6, max_size=6)


@settings(max_examples=30)
@given(near_home, near_home, st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_path_check_is_sound_near_cubes_and_with_a_held_piece(da, db, cx, cy):
    # Paths around home with cubes on and above the table next to the tool and a held cube: whatever dense
    # 0.25 deg sampling finds at least 1 deg wide, the batched coarse-to-fine check must find too.
    qa, qb = HOME + np.array(da), HOME + np.array(db)
    tcp = KIN.fk(HOME)[:3, 3]
    SCENE.set_cell_contents({"p": [tcp + np.array([cx, cy, -0.06])]}, [tcp + np.array([cy, cx, -0.12])])
    SCENE.set_held([np.array([0.0, 0.0, 0.0])])
    _assert_path_check_sound(qa, qb, 0.0125, 300)
    SCENE.set_cell_contents()
    SCENE.set_held(None)


def test_path_check_resolution_where_not_certified():
    # A joint-space descent (two waypoints, ~8 mm of TCP travel per degree) until the fingers, 3 mm wider
    # than a cube, straddle it: the bounds cannot certify the last part, so neighbouring checked
    # configurations there must be <= 1 deg and <= 5 mm apart.
    from skills.motion.cartesian import straight_line

    top = KIN.fk(HOME)
    bottom = top.copy()
    bottom[2, 3] -= 0.08
    line = straight_line(KIN, HOME, bottom)
    assert line.ok
    SCENE.set_cell_contents({"p": [bottom[:3, 3]]}, [])
    SCENE.set_held(None)
    seen: list[np.ndarray] = []
    original = SCENE._evaluate

    def recording(qs, *args, **kwargs):
        seen.extend(np.atleast_2d(qs))
        return original(qs, *args, **kwargs)

    SCENE._evaluate = recording
    try:
        check = SCENE.check_joint_path([HOME, line.joints[-1]], 0.015)
    finally:
        del SCENE._evaluate
    assert check.free
    order = np.argsort([KIN.fk(q)[2, 3] for q in seen])[::-1]
    rows = np.array(seen)[order]
    tcp = np.array([KIN.fk(q)[:3, 3] for q in rows])
    near = tcp[:, 2] < bottom[2, 3] + 0.03  # the fingers are beside the cube here
    steps_mm = np.linalg.norm(np.diff(tcp[near], axis=0), axis=1) * 1e3
    assert len(steps_mm) >= 5 and np.max(steps_mm) <= 5.0 + 1e-6
    far_steps_mm = np.linalg.norm(np.diff(tcp[~near], axis=0), axis=1) * 1e3
    assert np.max(far_steps_mm) > 5.0  # up there the first pass (1 deg) is certified and not refined
    assert np.max(np.abs(np.diff(rows[near], axis=0))) <= math.radians(1.0) + 1e-9
    SCENE.set_cell_contents()
