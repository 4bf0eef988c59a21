"""The robot behind one interface: a simulation implements it now, a driver for the real
IRB 120 controller could later (see docs/robot.md: ABB's EGM for streamed joint targets, RWS
for programs and I/O).

An implementation provides five primitives; poses and the camera transform follow from them
and the kinematics of :mod:`system.robot.kinematics`. Every command is checked before anything
moves: a refusal (:class:`~system.robot.errors.RobotError`) leaves the arm where it was.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from oognet.sim.camera import RGBDFrame
from system.robot.kinematics import (
    TOOL0_TO_TCP,
    camera_pose,
    forward_kinematics,
    inverse_kinematics,
)
from system.robot.trajectory import JointTrajectory


@dataclass(frozen=True)
class JointState:
    """Axis angles ``q_rad`` (6,) in the ABB convention, speeds ``qdot_rad_s`` (6,), and the
    gripper's opening (metres)."""

    q_rad: np.ndarray
    qdot_rad_s: np.ndarray
    gripper_opening_m: float


@dataclass(frozen=True)
class Motion:
    """A joint motion: what was commanded (sent to the controller each cycle) and the joint
    states measured while it ran (including the settling after the last command)."""

    commanded: JointTrajectory
    measured: JointTrajectory


class Robot(ABC):
    """An IRB 120 with a parallel-plate gripper and an RGB-D camera on link 5."""

    @abstractmethod
    def move_joints(self, q_target: np.ndarray, *, duration_s: float | None = None,
                    speed_fraction: float = 1.0) -> Motion:
        """Move to axis angles ``q_target`` (6,) rad by the synchronised quintic profile of
        :mod:`system.robot.trajectory`; refuses targets outside the ranges and durations
        needing more than the maximum speeds before moving."""

    @abstractmethod
    def joint_state(self) -> JointState:
        """The measured joint state now."""

    @abstractmethod
    def open_gripper(self, width_m: float) -> float:
        """Open the plates to ``width_m`` (0 to the maximum opening); returns the opening."""

    @abstractmethod
    def close_gripper(self) -> float:
        """Close the plates until they stop (on an object or at zero); returns the opening."""

    @abstractmethod
    def camera_frame(self) -> RGBDFrame:
        """One RGB-D view of the arm's camera: RGB, depth (metres) and segmentation."""

    def camera_pose(self) -> np.ndarray:
        """The camera's optical frame in the base frame (eq. 4.4's ``R`` and ``c``)."""
        return camera_pose(self.joint_state().q_rad)

    def tool_pose(self, tool: np.ndarray = TOOL0_TO_TCP) -> np.ndarray:
        """Pose of ``tool`` (a frame in ``tool0``; default the gripper's TCP) in the base
        frame."""
        return forward_kinematics(self.joint_state().q_rad) @ tool

    def move_to_pose(self, pose: np.ndarray, tool: np.ndarray = TOOL0_TO_TCP,
                     **motion) -> Motion:
        """Put ``tool`` at ``pose`` (base frame) by the IK solution nearest the current
        configuration; raises :class:`~system.robot.errors.UnreachablePose` or
        :class:`~system.robot.errors.OutsideJointLimits` without moving."""
        q = inverse_kinematics(pose, self.joint_state().q_rad, tool)
        return self.move_joints(q, **motion)
