"""Joint-space motion: a synchronised quintic (minimum-jerk) profile.

Every axis follows ``q(t) = q0 + (q1 - q0) s(t / T)`` with ``s(x) = 10 x^3 - 15 x^4 + 6 x^5``,
so all axes start and stop together with zero speed and acceleration. The peak speed of axis
i is ``15/8 |q1_i - q0_i| / T`` and its peak acceleration ``10/sqrt(3) |q1_i - q0_i| / T^2``;
the shortest ``T`` keeping every axis at or below its maximum speed (times
``speed_fraction``) and the planner's acceleration is chosen, rounded up to whole control
cycles. The path between the two (in-range) ends is monotone per axis, so it never leaves
the joint ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from system.robot.errors import OutsideJointLimits, SpeedLimitExceeded
from system.robot.irb120_spec import AXES, joint_limits_rad, max_accels_rad_s2, max_speeds_rad_s
from system.robot.kinematics import limit_violations

PEAK_SPEED_FACTOR = 15.0 / 8.0  # max of s'(x) on [0, 1]
PEAK_ACCEL_FACTOR = 10.0 / math.sqrt(3.0)  # max of |s''(x)| on [0, 1]
START_TOL_RAD = 1e-3  # how far past a limit a measured start may be (simulation residual)


@dataclass(frozen=True)
class JointTrajectory:
    """Joint states over time: ``t_s`` (N,), ``q_rad`` (N, 6), ``qdot_rad_s`` (N, 6)."""

    t_s: np.ndarray
    q_rad: np.ndarray
    qdot_rad_s: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self.t_s) else 0.0


def check_joint_target(q_rad: np.ndarray) -> np.ndarray:
    """``q_rad`` as a float array (6,) inside the axis ranges, else :class:`ValueError`
    (shape, non-finite) or :class:`OutsideJointLimits` naming each joint and limit."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"a joint target must be 6 finite angles in radians, got {q}")
    bad = limit_violations(q)
    if bad:
        raise OutsideJointLimits("joint target outside the joint limits: " + ", ".join(bad))
    return q


def quintic_duration_s(q_start: np.ndarray, q_target: np.ndarray,
                       speed_fraction: float = 1.0) -> float:
    """The shortest duration of the quintic profile keeping every axis within
    ``speed_fraction`` of its maximum speed and within its acceleration."""
    if not 0.0 < speed_fraction <= 1.0:
        raise ValueError(f"speed_fraction must be in (0, 1], got {speed_fraction}")
    dq = np.abs(np.subtract(q_target, q_start))
    by_speed = PEAK_SPEED_FACTOR * dq / (max_speeds_rad_s() * speed_fraction)
    by_accel = np.sqrt(PEAK_ACCEL_FACTOR * dq / max_accels_rad_s2())
    return float(max(np.max(by_speed), np.max(by_accel)))


def _too_fast(dq: np.ndarray, duration_s: float) -> list[str]:
    """``"joint 1 needs 469 deg/s > 250"`` for each axis a ``duration_s`` motion overdrives."""
    t = max(duration_s, 1e-12)
    out = []
    for k, (d, axis) in enumerate(zip(np.abs(dq), AXES, strict=True), start=1):
        speed, accel = math.degrees(PEAK_SPEED_FACTOR * d / t), math.degrees(
            PEAK_ACCEL_FACTOR * d / t ** 2)
        if speed > axis.max_speed_deg_s:
            out.append(f"joint {k} needs {speed:.0f} deg/s > {axis.max_speed_deg_s:g}")
        if accel > axis.max_accel_deg_s2:
            out.append(f"joint {k} needs {accel:.0f} deg/s^2 > {axis.max_accel_deg_s2:g}")
    return out


def plan_joint_motion(q_start: np.ndarray, q_target: np.ndarray, dt_s: float,
                      duration_s: float | None = None,
                      speed_fraction: float = 1.0) -> JointTrajectory:
    """The commanded trajectory from ``q_start`` to ``q_target``, one sample per control cycle
    ``dt_s`` from t = 0 to t = T.

    Parameters
    ----------
    q_start, q_target : ndarray (6,)
        Axis angles in radians; both must lie inside the ranges (the start, a measured
        state, up to ``START_TOL_RAD`` outside: it is clipped onto the range).
    dt_s : float
        Control cycle (seconds).
    duration_s : float, optional
        Requested duration; default the shortest within ``speed_fraction`` of the speed
        limits and within the accelerations. A duration too short for either is refused.
    speed_fraction : float
        Fraction of each maximum speed used when ``duration_s`` is not given.

    Returns
    -------
    JointTrajectory
        Commanded positions and speeds, ending exactly at ``q_target``.

    Raises
    ------
    OutsideJointLimits
        An end lies outside a range.
    SpeedLimitExceeded
        ``duration_s`` would need an axis beyond its maximum speed or acceleration.
    """
    q1 = check_joint_target(q_target)
    q0 = np.asarray(q_start, dtype=float)
    lower, upper = joint_limits_rad()
    if np.any(q0 < lower - START_TOL_RAD) or np.any(q0 > upper + START_TOL_RAD):
        raise OutsideJointLimits("the start lies outside the joint limits: "
                                 + ", ".join(limit_violations(q0)))
    q0 = np.clip(q0, lower, upper)  # a measured start may sit a solver residual past a limit
    if duration_s is None:
        duration_s = quintic_duration_s(q0, q1, speed_fraction)
    elif duration_s < (shortest := quintic_duration_s(q0, q1)) - 1e-12:
        raise SpeedLimitExceeded(f"a {duration_s:.3f} s motion exceeds the axis limits ("
                                 f"{', '.join(_too_fast(q1 - q0, duration_s))}); the shortest "
                                 f"is {shortest:.3f} s")
    steps = max(1, math.ceil(duration_s / dt_s - 1e-9))
    total = steps * dt_s
    t = np.arange(steps + 1) * dt_s
    x = t / total
    s = 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5
    ds = (30 * x ** 2 - 60 * x ** 3 + 30 * x ** 4) / total
    dq = q1 - q0
    q = q0 + s[:, None] * dq
    q[-1] = q1
    return JointTrajectory(t_s=t, q_rad=q, qdot_rad_s=ds[:, None] * dq)
