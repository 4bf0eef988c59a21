"""Refusals of the robot: each names what is wrong, and nothing has moved when one is raised."""

from __future__ import annotations


class RobotError(Exception):
    """A command the robot refuses; the arm has not moved."""


class UnreachablePose(RobotError):
    """No joint configuration reaches the pose (the wrist centre is out of reach)."""


class OutsideJointLimits(RobotError):
    """The pose or the joint target is reached only outside the axis working ranges."""


class SpeedLimitExceeded(RobotError):
    """The requested motion would need an axis beyond its maximum speed (or the planner's
    acceleration)."""
