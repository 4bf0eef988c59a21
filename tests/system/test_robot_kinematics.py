"""IRB 120 kinematics: the ABB zero pose, the DH mapping, closed-form IK round trips, and the
refusals of unreachable and out-of-range poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from system.robot.dh import abb_to_dh, dh_frames, dh_to_abb
from system.robot.errors import OutsideJointLimits, UnreachablePose
from system.robot.irb120_spec import GEOMETRY, joint_limits_rad
from system.robot.kinematics import (
    TOOL0_TO_TCP,
    all_ik_solutions,
    branch_solutions,
    forward_kinematics,
    homogeneous,
    ik_solutions,
    inverse_kinematics,
    rotation_angle_rad,
    tcp_pose,
    within_limits,
)

POSITION_TOL_M = 1e-3  # the round-trip tolerances
ORIENTATION_TOL_RAD = math.radians(0.1)
LOWER, UPPER = joint_limits_rad()


def random_configurations(n: int, seed: int) -> np.ndarray:
    """``n`` configurations inside the ranges, away from the wrist, shoulder and elbow
    singularities (where two branches meet or only a sum of two angles is defined)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = rng.uniform(LOWER, UPPER)
        wrist = dh_frames(q)[4][:3, 3]
        elbow = q[2] + math.atan2(GEOMETRY.forearm_m, GEOMETRY.forearm_offset_m)
        if (abs(math.sin(q[4])) > 0.05 and abs(math.sin(elbow)) > 0.05
                and math.hypot(wrist[0], wrist[1]) > 0.02):
            out.append(q)
    return np.array(out)


def test_the_abb_zero_is_upper_arm_vertical_forearm_horizontal():
    # ABB's tool0 at the zero jointtarget: x = 302 + 72 mm, z = 290 + 270 + 70 mm, flange
    # normal (tool0 z) along base +x and tool0 x pointing down: quaternion [0.7071, 0, 0.7071, 0]
    pose = forward_kinematics(np.zeros(6))
    np.testing.assert_allclose(pose[:3, 3], [0.374, 0.0, 0.630], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 0], [0, 0, -1], atol=1e-12)
    elbow = dh_frames(np.zeros(6))[2][:3, 3]
    np.testing.assert_allclose(elbow, [0, 0, GEOMETRY.base_to_axis2_m + GEOMETRY.upper_arm_m],
                               atol=1e-12)


def test_positive_axis_2_and_3_tilt_forward_and_down():
    base = forward_kinematics(np.zeros(6))[:3, 3]
    forward = forward_kinematics(np.radians([0, 10, 0, 0, 0, 0]))[:3, 3]
    down = forward_kinematics(np.radians([0, 0, 10, 0, 0, 0]))[:3, 3]
    left = forward_kinematics(np.radians([10, 0, 0, 0, 0, 0]))[:3, 3]
    assert forward[0] > base[0] - 0.1 and forward[2] < base[2]  # whole arm leans forward
    assert down[2] < base[2] and abs(down[1]) < 1e-12
    assert left[1] > 0  # axis 1 positive turns counter-clockwise seen from above


def test_dh_mapping_offsets_only_axis_2():
    q = np.radians([10, 20, 30, 40, 50, 60])
    np.testing.assert_allclose(np.degrees(abb_to_dh(q)), [10, -70, 30, 40, 50, 60])
    np.testing.assert_allclose(dh_to_abb(abb_to_dh(q)), q)


def test_reach_is_the_stretched_arm():
    # the spec's 0.58 m reach equals the upper arm plus the axis-3-to-wrist line
    assert GEOMETRY.upper_arm_m + math.hypot(GEOMETRY.forearm_offset_m, GEOMETRY.forearm_m) \
        == pytest.approx(GEOMETRY.reach_m, abs=0.002)


def test_ik_round_trip_on_random_reachable_poses():
    rng = np.random.default_rng(0)
    for q_true in random_configurations(200, seed=3):
        target = forward_kinematics(q_true)
        q_start = np.clip(q_true + rng.normal(0, 0.02, 6), LOWER, UPPER)
        q = inverse_kinematics(target, q_start)
        reached = forward_kinematics(q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < POSITION_TOL_M
        assert rotation_angle_rad(reached[:3, :3], target[:3, :3]) < ORIENTATION_TOL_RAD
        np.testing.assert_allclose(q, q_true, atol=1e-6)  # the nearest is the one we came from


def test_every_solution_is_inside_the_limits_and_reaches_the_target():
    counts = []
    for q_true in random_configurations(100, seed=4):
        target = forward_kinematics(q_true)
        solutions = ik_solutions(target)
        counts.append(len(branch_solutions(target)))
        assert within_limits(solutions).all()
        assert np.any(np.all(np.abs(solutions - q_true) < 1e-6, axis=1))
        for q in solutions:
            fk = forward_kinematics(q)
            assert np.linalg.norm(fk[:3, 3] - target[:3, 3]) < 1e-7
            assert rotation_angle_rad(fk[:3, :3], target[:3, :3]) < 1e-7
    assert max(counts) == 8  # axis 1 front/back x elbow x wrist flip


def test_axis_6_turns_are_offered_inside_its_400_deg_range():
    q = np.radians([20, 10, -10, 30, 40, 30])
    sixes = np.sort(np.degrees(all_ik_solutions(forward_kinematics(q))[:, 5]))
    assert np.any(np.isclose(sixes, 30)) and np.any(np.isclose(sixes, 390))
    assert np.any(np.isclose(sixes, -330))
    near = inverse_kinematics(forward_kinematics(q), np.radians([20, 10, -10, 30, 40, 380]))
    assert math.degrees(near[5]) == pytest.approx(390)


def test_tool_frame_ik_puts_the_tcp_on_the_target():
    q_true = np.radians([-30, 25, 15, 10, 60, -45])
    q = inverse_kinematics(tcp_pose(q_true), np.zeros(6), tool=TOOL0_TO_TCP)
    np.testing.assert_allclose(tcp_pose(q), tcp_pose(q_true), atol=1e-9)


def test_wrist_singularity_keeps_the_current_axis_4():
    q_true = np.radians([10, 20, 5, 0, 0, 30])  # axis 5 at zero: only q4 + q6 is fixed
    q_now = np.radians([10, 20, 5, 25, 0, 0])
    q = inverse_kinematics(forward_kinematics(q_true), q_now)
    assert math.degrees(q[3]) == pytest.approx(25)
    assert math.degrees(q[3] + q[5]) == pytest.approx(30)
    np.testing.assert_allclose(forward_kinematics(q), forward_kinematics(q_true), atol=1e-9)


def test_unreachable_position_says_by_how_much():
    pose = homogeneous(np.eye(3), [0.9, 0.0, 0.3])
    with pytest.raises(UnreachablePose, match=r"out of reach: .* m beyond the reach"):
        inverse_kinematics(pose, np.zeros(6))
    too_close = forward_kinematics(np.zeros(6))
    # flange normal along +x, the wrist centre 30 mm above axis 2: the arm folds no closer
    # than |270 - 310| = 40 mm
    too_close[:3, 3] = [GEOMETRY.wrist_to_flange_m, 0.0, GEOMETRY.base_to_axis2_m + 0.030]
    with pytest.raises(UnreachablePose, match="0.0100 m inside the minimum distance"):
        inverse_kinematics(too_close, np.zeros(6))


def test_pose_reached_only_outside_the_limits_names_the_joints():
    # axis 5 at 150 deg: the flange turned back onto the forearm. Of the 8 branches the
    # direct one needs joint 5 > +120 deg; the shoulder-back ones need joint 1 = 180 deg
    target = forward_kinematics(np.radians([0, 0, 0, 0, 150, 0]))
    with pytest.raises(OutsideJointLimits, match=r"joint 5 = 150.0 deg > \+120 deg") as err:
        inverse_kinematics(target, np.zeros(6))
    assert "joint 1 = 180.0 deg > +165 deg" in str(err.value)
    target = forward_kinematics(np.radians([0, 0, 80, 0, 0, 0]))
    with pytest.raises(OutsideJointLimits, match=r"joint 3 = 80.0 deg > \+70 deg"):
        ik_solutions(target)
