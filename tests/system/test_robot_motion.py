"""Joint motion of the pybullet IRB 120: the synchronised quintic profile within the ranges
and speed limits, joint states reported along the way, and commands refused before moving."""

from __future__ import annotations

import math

import numpy as np
import pytest

from system.robot.errors import OutsideJointLimits, SpeedLimitExceeded, UnreachablePose
from system.robot.irb120_spec import GRIPPER, joint_limits_rad, max_accels_rad_s2, max_speeds_rad_s
from system.robot.kinematics import homogeneous
from system.robot.pybullet_robot import PybulletRobot
from system.robot.trajectory import PEAK_SPEED_FACTOR, plan_joint_motion

LOWER, UPPER = joint_limits_rad()
VMAX = max_speeds_rad_s()


@pytest.fixture(scope="module")
def robot():
    r = PybulletRobot()
    yield r
    r.close()


def test_plan_is_synchronised_and_at_most_the_speed_limits():
    q0, q1 = np.zeros(6), np.radians([90, -40, 30, 150, -100, 380])
    plan = plan_joint_motion(q0, q1, dt_s=0.004)
    # axis 6 sets the duration: 15/8 * 380 deg / 420 deg/s = 1.696 s, rounded up to 4 ms
    assert plan.duration_s == pytest.approx(math.ceil(15 / 8 * 380 / 420 / 0.004) * 0.004)
    peak = np.abs(plan.qdot_rad_s).max(axis=0)
    assert np.all(peak <= VMAX + 1e-12)
    assert peak[5] == pytest.approx(VMAX[5], rel=5e-3)  # the limiting axis runs at full speed
    np.testing.assert_allclose(peak / np.abs(q1 - q0), PEAK_SPEED_FACTOR / plan.duration_s,
                               rtol=1e-3)  # every axis on the same profile
    np.testing.assert_array_equal(plan.q_rad[-1], q1)
    np.testing.assert_allclose(plan.qdot_rad_s[[0, -1]], 0.0, atol=1e-12)
    accel = np.abs(np.diff(plan.qdot_rad_s, axis=0)).max(axis=0) / 0.004
    assert np.all(accel <= max_accels_rad_s2())


def test_a_short_move_is_stretched_to_the_accelerations():
    # 1 deg on axis 1: the speed alone would allow 7.5 ms (an 1,800 rad/s^2 jerk); the
    # acceleration of 1000 deg/s^2 needs T = sqrt(10/sqrt(3) * 1 / 1000) = 76 ms
    plan = plan_joint_motion(np.zeros(6), np.radians([1, 0, 0, 0, 0, 0]), dt_s=0.004)
    assert plan.duration_s == pytest.approx(math.ceil(math.sqrt(10 / math.sqrt(3) / 1000)
                                                      / 0.004) * 0.004)
    accel = np.abs(np.diff(plan.qdot_rad_s[:, 0])).max() / 0.004
    assert accel <= max_accels_rad_s2()[0]
    with pytest.raises(SpeedLimitExceeded, match=r"joint 1 needs \d+ deg/s\^2 > 1000"):
        plan_joint_motion(np.zeros(6), np.radians([1, 0, 0, 0, 0, 0]), dt_s=0.004,
                          duration_s=0.02)


def test_motion_reports_joint_states_within_limits_and_ends_at_the_target(robot):
    target = np.radians([60, 30, -20, 90, 45, 200])
    motion = robot.move_joints(target, speed_fraction=0.8)
    measured, commanded = motion.measured, motion.commanded
    assert len(measured.t_s) >= len(commanded.t_s) > 100 and np.all(np.diff(measured.t_s) > 0)
    for traj in (commanded, measured):
        assert np.all(traj.q_rad >= LOWER - 1e-9) and np.all(traj.q_rad <= UPPER + 1e-9)
    assert np.all(np.abs(commanded.qdot_rad_s) <= 0.8 * VMAX + 1e-12)
    assert np.all(np.abs(measured.qdot_rad_s) <= VMAX * (1 + 1e-3))  # solver residual
    np.testing.assert_allclose(measured.q_rad[-1], target, atol=robot.settle_tol_rad)
    np.testing.assert_allclose(robot.joint_state().q_rad, target, atol=robot.settle_tol_rad)
    # the simulated arm follows the command within one control cycle at full speed
    n = len(commanded.t_s)
    assert np.max(np.abs(measured.q_rad[:n] - commanded.q_rad)) < 1.2 * VMAX.max() * robot.dt_s


def test_out_of_range_target_is_refused_without_motion(robot):
    before = robot.joint_state().q_rad
    with pytest.raises(OutsideJointLimits, match=r"joint 3 = 80.0 deg > \+70 deg"):
        robot.move_joints(np.radians([0, 0, 80, 0, 0, 0]))
    with pytest.raises(ValueError, match="6 finite angles"):
        robot.move_joints(np.array([0.0, np.nan, 0, 0, 0, 0]))
    np.testing.assert_array_equal(robot.joint_state().q_rad, before)


def test_too_fast_a_motion_is_refused_without_motion(robot):
    before = robot.joint_state().q_rad
    target = before + np.radians([50, 0, 0, 0, 0, 0])
    # 15/8 * 50 deg / 0.2 s = 469 deg/s > 250 deg/s on axis 1
    with pytest.raises(SpeedLimitExceeded, match="joint 1 needs 469 deg/s > 250"):
        robot.move_joints(target, duration_s=0.2)
    np.testing.assert_array_equal(robot.joint_state().q_rad, before)


def test_unreachable_pose_is_refused_without_motion(robot):
    before = robot.joint_state().q_rad
    with pytest.raises(UnreachablePose, match="out of reach"):
        robot.move_to_pose(homogeneous(np.eye(3), [1.0, 0.2, 0.4]))
    np.testing.assert_array_equal(robot.joint_state().q_rad, before)


def test_move_to_pose_puts_the_tcp_there(robot):
    down = np.array([[0.0, -1, 0], [-1, 0, 0], [0, 0, -1]])  # approach straight down
    target = homogeneous(down, [0.40, -0.10, 0.15])
    robot.move_to_pose(target)
    reached = robot.tool_pose()
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
    np.testing.assert_allclose(reached[:3, :3], down, atol=2e-3)


def test_gripper_opens_to_a_width_closes_and_refuses_beyond_its_stroke(robot):
    assert robot.open_gripper(0.05) == pytest.approx(0.05, abs=5e-4)
    assert robot.close_gripper() == pytest.approx(0.0, abs=5e-4)
    with pytest.raises(OutsideJointLimits, match="gripper opening 0.0900 m outside 0..0.085"):
        robot.open_gripper(0.09)
    assert robot.open_gripper(GRIPPER.max_opening_m) == pytest.approx(0.085, abs=5e-4)


def test_a_start_a_residual_past_a_limit_is_clipped_a_real_violation_refused():
    start = np.r_[UPPER[0] + 1e-5, np.zeros(5)]  # e.g. a measured state after a move to +165
    plan = plan_joint_motion(start, np.zeros(6), dt_s=0.004)
    assert plan.q_rad[0, 0] == UPPER[0] and np.all(plan.q_rad[:, 0] <= UPPER[0])
    with pytest.raises(OutsideJointLimits, match="start lies outside"):
        plan_joint_motion(np.r_[UPPER[0] + 0.01, np.zeros(5)], np.zeros(6), dt_s=0.004)
