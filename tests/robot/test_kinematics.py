"""Our M0609 + RG2 model against the vendor URDF, IK round trips over all 8 branches, limits and tooling."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from world_model.robot.joint_limits import DEFAULT_LIMITS, JointLimits
from world_model.robot.kinematics import URDF_PATH, M0609Kinematics, rotation_angle, solution_space
from world_model.robot.tooling import RG2

REFERENCE = Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "m0609" / "m0609.urdf"

KIN = M0609Kinematics()


def test_fk_matches_vendor_urdf_over_1000_configurations():
    if not REFERENCE.exists():
        pytest.skip(f"vendor URDF not found at {REFERENCE} (CI keeps ../shared beside the checkout)")
    import placo

    ref = placo.RobotWrapper(str(REFERENCE), placo.Flags.ignore_collisions)
    rng = np.random.default_rng(1)
    worst_pos = worst_rot = 0.0
    for _ in range(1000):
        q = rng.uniform(DEFAULT_LIMITS.lower, DEFAULT_LIMITS.upper)
        ref.state.q[7:13] = q
        ref.update_kinematics()
        expected = ref.get_T_world_frame("link_6")
        ours = KIN.fk(q, "link_6")
        worst_pos = max(worst_pos, float(np.linalg.norm(ours[:3, 3] - expected[:3, 3])))
        worst_rot = max(worst_rot, rotation_angle(ours[:3, :3].T @ expected[:3, :3]))
    assert worst_pos <= 1e-4
    assert np.rad2deg(worst_rot) <= 0.01


def test_fk_known_poses_from_facts():
    home = KIN.fk(np.deg2rad([0, 0, 90, 0, 90, 0]), "link_6")
    np.testing.assert_allclose(home[:3, 3], [0.368, 0.0062, 0.4245], atol=5e-4)
    assert home[2, 2] < -0.999  # flange points down
    straight = KIN.fk(np.zeros(6), "link_6")
    np.testing.assert_allclose(straight[:3, 3], [0.0, 0.0062, 1.0345], atol=5e-4)
    forward = KIN.fk(np.deg2rad([0, 90, 0, 0, 0, 0]), "link_6")
    np.testing.assert_allclose(forward[:3, 3], [0.900, 0.0062, 0.1345], atol=5e-4)


def test_tcp_and_fingers_follow_tooling():
    q = np.deg2rad([10, 20, 80, 5, 70, 30])
    flange, tcp = KIN.frame_poses(q, ("link_6", "tcp"))
    offset = flange[:3, :3].T @ (tcp[:3, 3] - flange[:3, 3])
    np.testing.assert_allclose(offset, [0, 0, RG2.flange_to_tcp], atol=1e-9)
    text = URDF_PATH.read_text()
    assert f'upper="{RG2.stroke_max / 2:g}"' in text  # each finger travels half the stroke
    fs = RG2.finger_size
    assert f'size="{fs[0]:.3f} {fs[1]:.3f} {fs[2]:.3f}"' in text


def test_housing_size_matches_the_urdf_collision_box():
    # The housing's long side (149 mm) lies along the closing axis x in the URDF; tooling must agree axis by axis.
    import xml.etree.ElementTree as ET

    link = next(k for k in ET.parse(URDF_PATH).getroot().iter("link") if k.get("name") == "rg2_body")
    size = tuple(float(v) for v in link.find("collision/geometry/box").get("size").split())
    np.testing.assert_allclose(RG2.body_size, size, atol=1e-9)
    assert RG2.body_size[0] > RG2.body_size[1]  # long side along the fingers' motion


def test_home_is_solution_space_2():
    assert solution_space(np.deg2rad([0, 0, 90, 0, 90, 0])) == 2


def _regular(q: np.ndarray) -> bool:
    """Away from the three arm singularities, where the branch of a configuration is well defined."""
    wrist = KIN.fk(q, "link_5")[:3, 3]
    return abs(np.sin(q[4])) > 0.05 and abs(np.sin(q[2])) > 0.05 and np.hypot(wrist[0], wrist[1]) > 0.03


joint_configs = st.tuples(
    st.floats(-3.0, 3.0), st.floats(-2.5, 2.5), st.floats(-2.4, 2.4),
    st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
).map(np.array).filter(_regular)


@given(joint_configs)
@example(np.array([0.0, 0.875, -2.25, 0.0, 0.0625, 0.0]))
def test_ik_round_trip_recovers_the_configuration_and_all_solutions_reach_the_pose(q):
    target = KIN.fk(q)
    solutions = KIN.ik(target, reference_q=q)
    # 1e-5 rad: the solver stops at 1e-6 m, which leaves 1-3e-6 rad in the joints of a folded arm (the example).
    assert any(np.max(np.abs(s.q - q)) < 1e-5 for s in solutions)
    assert solution_space(q) in {s.sol_space for s in solutions}
    assert len({s.sol_space for s in solutions}) == len(solutions)
    for s in solutions:
        reached = KIN.fk(s.q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-6
        assert rotation_angle(reached[:3, :3].T @ target[:3, :3]) < 1e-6
        assert DEFAULT_LIMITS.within_soft(s.q, 1e-7)


def test_ik_solutions_at_a_singular_pose_are_still_exact():
    # Arm straight up (elbow stretched, wrist centre on the J1 axis's offset cylinder): whatever IK returns
    # must reach the pose.
    target = KIN.fk(np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
    for s in KIN.ik(target):
        assert np.linalg.norm(KIN.fk(s.q)[:3, 3] - target[:3, 3]) < 1e-6


def test_ik_finds_all_eight_branches_for_a_comfortable_pose():
    target = KIN.fk(np.deg2rad([20, 10, 80, 30, 60, -40]))
    spaces = {s.sol_space for s in KIN.ik(target)}
    assert spaces == set(range(8))


def test_ik_respects_software_margins():
    # J3 at 147 deg is inside the hardware range (150) but outside the default 5 deg margin.
    q = np.deg2rad([0, 30, 147, 0, 60, 0])
    target = KIN.fk(q)
    assert not any(np.max(np.abs(s.q - q)) < 1e-6 for s in KIN.ik(target, reference_q=q))
    loose = M0609Kinematics(DEFAULT_LIMITS.with_margins_deg((0, 0, 0, 0, 0, 0)))
    assert any(np.max(np.abs(s.q - q)) < 1e-6 for s in loose.ik(target, reference_q=q))


def test_unreachable_pose_has_no_solution():
    target = np.eye(4)
    target[:3, 3] = [1.5, 0.0, 0.3]
    assert KIN.ik(target) == []


def test_joint_limit_margins_and_distance():
    limits = JointLimits()
    np.testing.assert_allclose(np.rad2deg(limits.soft_upper), [350, 355, 145, 350, 355, 350])
    q = np.deg2rad([0, 0, 144, 0, 0, 0])
    assert limits.within_soft(q)
    assert np.rad2deg(limits.distance_to_soft(q))[2] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        limits.with_margins_deg((400, 0, 0, 0, 0, 0))
