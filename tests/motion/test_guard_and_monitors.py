"""Singularity guard decisions on constructed singular configurations, and the runtime monitors."""

import math

import numpy as np

from skills.motion.monitors import MotionMonitor
from skills.motion.singularity_guard import GuardAction, decide, measures, violations
from world_model.robot.joint_limits import DEFAULT_LIMITS
from world_model.robot.kinematics import A3, D4, M0609Kinematics

KIN = M0609Kinematics()
HEALTHY = np.deg2rad([10, 20, 80, 30, 60, -40])


def test_healthy_configuration_has_no_violation():
    assert violations(HEALTHY, DEFAULT_LIMITS) == []
    assert measures(KIN, HEALTHY).sigma_min > 0.05


def test_wrist_singularity_j5_zero():
    q = HEALTHY.copy()
    q[4] = math.radians(2.0)
    found = violations(q, DEFAULT_LIMITS)
    assert any(r.startswith("wrist singularity") for r in found)
    assert measures(KIN, q).sigma_min < 0.2 * measures(KIN, HEALTHY).sigma_min
    q[4] = 0.0
    assert measures(KIN, q).sigma_min < 1e-4  # not 0: the vendor rounding of pi/2 tilts the axes by 2e-4 rad


def test_elbow_stretched():
    q = HEALTHY.copy()
    q[2] = math.radians(3.0)
    assert any(r.startswith("elbow stretched") for r in violations(q, DEFAULT_LIMITS))
    q[2] = 0.0
    assert measures(KIN, q).sigma_min < 1e-3


def test_wrist_centre_on_the_j1_axis():
    q2 = math.radians(30.0)
    q3 = math.asin(-A3 * math.sin(q2) / D4) - q2  # puts the wrist centre above the J1 axis (reach 0)
    q = np.array([0.3, q2, q3, 0.2, 1.0, 0.0])
    wrist = KIN.fk(q, "link_5")[:3, 3]
    assert np.hypot(wrist[0], wrist[1]) < 0.0065  # only the shoulder offset d2 (+ the vendor's rounding) remains
    found = violations(q, DEFAULT_LIMITS)
    assert any(r.startswith("shoulder singularity") for r in found)


def test_crossing_between_samples_is_caught():
    a, b = HEALTHY.copy(), HEALTHY.copy()
    a[4], b[4] = math.radians(30), math.radians(-30)
    assert any("crosses" in r for r in violations(np.array([a, b]), DEFAULT_LIMITS))


def test_joint_limit_proximity():
    q = HEALTHY.copy()
    q[2] = math.radians(146.0)  # past the 145 deg software limit
    assert any(r.startswith("joint limit: J3") for r in violations(q, DEFAULT_LIMITS))


def test_decisions_in_order_other_branch_then_split_then_regrasp():
    assert decide({2: [], 3: []}, 2, True, True).action is GuardAction.PROCEED
    d = decide({2: ["wrist singularity: J5 1.0 deg at sample 0"], 3: []}, 2, True, True)
    assert d.action is GuardAction.OTHER_BRANCH and "solution space 3" in d.reason and "J5" in d.reason
    assert decide({2: ["x"], 3: ["y"]}, 2, True, True).action is GuardAction.INTERMEDIATE_WAYPOINT
    assert decide({2: ["x"], 3: ["y"]}, 2, False, True).action is GuardAction.REGRASP
    assert decide({2: ["x"]}, 2, False, False).action is GuardAction.INFEASIBLE


def test_monitor_reports_each_kind():
    monitor = MotionMonitor()
    assert not monitor.check(HEALTHY, np.zeros(6), (0.3, 0.0, 0.2), 0.1).stop
    verdict = monitor.check(np.deg2rad([0, 0, 148, 0, 90, 0]))
    assert verdict.stop and verdict.violations[0].kind == "joint_limit" and "J3" in verdict.violations[0].message
    verdict = monitor.check(HEALTHY, qd=np.deg2rad([0, 0, 0, 0, 0, 300]))
    assert verdict.violations[0].kind == "speed" and "J6" in verdict.violations[0].message
    verdict = monitor.check(HEALTHY, tcp_position=(0.6, 0.0, 0.1))
    assert verdict.violations[0].kind == "workspace"
    assert monitor.check(HEALTHY, tcp_speed=2.0).violations[0].kind == "speed"


def test_monitor_stops_at_first_bad_sample_of_a_trajectory():
    positions = [HEALTHY, HEALTHY, np.deg2rad([0, 0, 149, 0, 90, 0])]
    verdict = MotionMonitor().check_trajectory(positions, [np.zeros(6)] * 3)
    assert verdict.stop and verdict.violations[0].message.startswith("sample 2")
