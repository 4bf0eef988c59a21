"""Safety of the command path: 1,000 random targets (joint targets partly outside the ranges,
Cartesian targets partly out of reach, durations partly too short) never send a joint command
outside the ranges or above the speed limits, and every refusal leaves the arm still."""

from __future__ import annotations

import numpy as np
import pytest

from system.robot.errors import RobotError
from system.robot.irb120_spec import joint_limits_rad, max_accels_rad_s2, max_speeds_rad_s
from system.robot.kinematics import homogeneous
from system.robot.pybullet_robot import PybulletRobot

LOWER, UPPER = joint_limits_rad()
VMAX = max_speeds_rad_s()


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


@pytest.mark.slow
def test_random_targets_never_command_beyond_limits_or_speeds():
    robot = PybulletRobot()
    rng = np.random.default_rng(2024)
    moved = refused = 0
    for k in range(1000):
        before = robot.joint_state().q_rad
        duration = float(rng.uniform(0.05, 2.0)) if rng.random() < 0.3 else None
        try:
            if k % 2 == 0:  # joint target, up to 20 % beyond each range
                span = UPPER - LOWER
                q = rng.uniform(LOWER - 0.1 * span, UPPER + 0.1 * span)
                motion = robot.move_joints(q, duration_s=duration)
            else:  # Cartesian target in a box around the workspace, any orientation
                pose = homogeneous(random_rotation(rng), rng.uniform([-0.7, -0.7, -0.2],
                                                                     [0.7, 0.7, 0.9]))
                motion = robot.move_to_pose(pose, duration_s=duration)
        except RobotError as err:
            refused += 1
            assert "start" not in str(err)  # refusals are about the target, never the state
            np.testing.assert_array_equal(robot.joint_state().q_rad, before)
            continue
        moved += 1
        cmd, meas = motion.commanded, motion.measured
        assert np.all(cmd.q_rad >= LOWER) and np.all(cmd.q_rad <= UPPER)
        assert np.all(np.abs(cmd.qdot_rad_s) <= VMAX + 1e-12)
        assert np.all(np.abs(np.diff(cmd.q_rad, axis=0)) <= VMAX * np.diff(cmd.t_s)[:, None]
                      + 1e-12)  # speed also between samples
        dt = np.diff(cmd.t_s)[:, None]
        assert np.all(np.abs(np.diff(cmd.qdot_rad_s, axis=0)) <= max_accels_rad_s2() * dt
                      * (1 + 1e-9))
        assert np.all(meas.q_rad >= LOWER - 1e-3) and np.all(meas.q_rad <= UPPER + 1e-3)
        # pybullet's motors are capped at the maximum speeds; its solver's residual (gravity
        # on the loaded axes) passes them by up to ~1.5e-4 (relative) at full-speed commands
        assert np.all(np.abs(meas.qdot_rad_s) <= VMAX * (1 + 1e-3))
    assert moved > 200 and refused > 200  # both paths exercised (seed 2024: 215 moved)
    robot.close()
