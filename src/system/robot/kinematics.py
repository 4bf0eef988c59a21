"""Forward and closed-form inverse kinematics of the IRB 120 in ABB axis angles (radians).

Poses are homogeneous transforms (4, 4) in the robot's base frame. The flange frame is ABB's
``tool0``; the link-5 frame and the camera on it are the ones the URDF of
:mod:`system.robot.urdf` carries. The inverse kinematics is the spherical-wrist
decomposition of thesis 4.3.3: the wrist centre fixes axes 1-3 (eqs. 4.5-4.6), the rotation
``^3R_6 = ^3R_4 ^4R_5 ^5R_6`` fixes axes 4-6.
"""

from __future__ import annotations

import math

import numpy as np

from system.robot.dh import (
    DH5_TO_LINK5,
    DH6_TO_TOOL0,
    DH_A_M,
    DH_ALPHA_RAD,
    DH_D_M,
    abb_to_dh,
    dh_frames,
    dh_transform,
)
from system.robot.errors import OutsideJointLimits, UnreachablePose
from system.robot.irb120_spec import AXES, CAMERA_MOUNT, GRIPPER, joint_limits_rad, max_speeds_rad_s

_D1, _A2, _A3, _D4, _D6 = DH_D_M[0], DH_A_M[1], DH_A_M[2], DH_D_M[3], DH_D_M[5]
_L3 = math.hypot(_A3, _D4)  # axis 3 to the wrist centre
_PSI = math.atan2(_D4, _A3)  # angle of that line from the 70 mm offset
_SINGULAR = 1e-9
_LIMIT_TOL_RAD = 1e-9
_FK_CHECK_M = 1e-7
_LOWER, _UPPER = joint_limits_rad()
_VMAX = max_speeds_rad_s()


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """A (4, 4) transform from a rotation (3, 3) and a translation (3,)."""
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rotation, translation
    return t


def rotation_angle_rad(r_a: np.ndarray, r_b: np.ndarray) -> float:
    """The angle of the rotation taking ``r_a`` to ``r_b`` (both (3, 3)), accurate near 0."""
    chord = np.linalg.norm(r_a - r_b) / (2.0 * math.sqrt(2.0))
    return 2.0 * math.asin(min(1.0, float(chord)))


#: The camera's optical frame (z along the view, x image right, y image down) on link 5.
LINK5_TO_CAMERA = homogeneous(np.array([[0.0, 0.0, 1.0],
                                        [-1.0, 0.0, 0.0],
                                        [0.0, -1.0, 0.0]]),
                              np.array([CAMERA_MOUNT.forward_m, 0.0, CAMERA_MOUNT.above_m]))
#: The gripper's tool centre point (between the pads' middles) in ``tool0``.
TOOL0_TO_TCP = homogeneous(np.eye(3), np.array([0.0, 0.0, GRIPPER.tcp_m]))


def forward_kinematics(q_rad: np.ndarray) -> np.ndarray:
    """Pose of the flange (``tool0``) at axis angles ``q_rad`` (6,)."""
    return dh_frames(q_rad)[6] @ DH6_TO_TOOL0


def tcp_pose(q_rad: np.ndarray) -> np.ndarray:
    """Pose of the gripper's tool centre point."""
    return forward_kinematics(q_rad) @ TOOL0_TO_TCP


def link5_pose(q_rad: np.ndarray) -> np.ndarray:
    """Pose of the link-5 body frame (origin at the wrist centre)."""
    return dh_frames(q_rad)[5] @ DH5_TO_LINK5


def camera_pose(q_rad: np.ndarray) -> np.ndarray:
    """Pose of the camera's optical frame: ``R`` and ``c`` of eq. 4.4, from link 5."""
    return link5_pose(q_rad) @ LINK5_TO_CAMERA


def _wrap(angle_rad: np.ndarray | float) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle_rad, dtype=float), 2 * np.pi)


def _arm_solutions(p_wrist: np.ndarray, q_ref: np.ndarray) -> list[tuple[float, float, float]]:
    """Axes 1-3 ``(q1, q2, q3)`` placing the wrist centre at ``p_wrist`` (eqs. 4.5-4.6):
    axis 1 towards it or away from it, elbow up or down. Raises :class:`UnreachablePose`."""
    x, y, z = p_wrist
    radial = math.hypot(x, y)
    q1_front = float(q_ref[0]) if radial < _SINGULAR else math.atan2(y, x)
    s = z - _D1  # height above axis 2
    dist = math.hypot(radial, s)
    far, near = _A2 + _L3, abs(_A2 - _L3)
    if dist > far + 1e-12 or dist < near - 1e-12:
        gap = dist - far if dist > far else near - dist
        side = "beyond the reach" if dist > far else "inside the minimum distance"
        raise UnreachablePose(
            f"position out of reach: the wrist centre ({x:.4f}, {y:.4f}, {z:.4f}) m is "
            f"{dist:.4f} m from axis 2, {gap:.4f} m {side} "
            f"({near:.3f}..{far:.3f} m)")
    cos_g = np.clip((dist ** 2 - _A2 ** 2 - _L3 ** 2) / (2 * _A2 * _L3), -1.0, 1.0)
    gamma = math.acos(cos_g)  # angle between the upper arm and axis 3 -> wrist centre
    out = []
    for q1, r in ((q1_front, radial), (float(_wrap(q1_front + math.pi)), -radial)):
        for g in (gamma, -gamma):
            q3 = g - _PSI
            # the upper arm at q2 from vertical, forward positive; the wrist line at q2 + g
            q2 = math.atan2(r, s) - math.atan2(_L3 * math.sin(g), _A2 + _L3 * math.cos(g))
            out.append((q1, float(_wrap(q2)), float(_wrap(q3))))
    return out


def _wrist_solutions(r36: np.ndarray, q4_ref: float) -> list[tuple[float, float, float]]:
    """Axes 4-6 from ``^3R_6`` (thesis 4.3.3). With the DH table,
    ``^3R_6 = [[., ., -c4 s5], [., ., -s4 s5], [s5 c6, -s5 s6, c5]]``; both signs of s5 give a
    solution. At s5 = 0 only q4 + q6 is fixed: q4 stays at ``q4_ref``."""
    s5 = math.hypot(r36[0, 2], r36[1, 2])
    c5 = r36[2, 2]
    if s5 < _SINGULAR:
        if c5 < 0:  # q5 = 180 deg lies outside the +-120 deg range of axis 5
            return []
        return [(q4_ref, 0.0, math.atan2(r36[1, 0], r36[0, 0]) - q4_ref)]
    out = []
    for sign in (1.0, -1.0):
        q5 = math.atan2(sign * s5, c5)
        q4 = math.atan2(-sign * r36[1, 2], -sign * r36[0, 2])
        q6 = math.atan2(-sign * r36[2, 1], sign * r36[2, 0])
        out.append((q4, q5, q6))
    return out


def _joint6_turns(q: np.ndarray) -> list[np.ndarray]:
    """``q`` with axis 6 turned by whole turns, every variant inside its +-400 deg range."""
    out = []
    for k in range(-2, 3):
        q6 = q[5] + 2 * math.pi * k
        if _LOWER[5] - _LIMIT_TOL_RAD <= q6 <= _UPPER[5] + _LIMIT_TOL_RAD:
            variant = q.copy()
            variant[5] = q6
            out.append(variant)
    return out


def limit_violations(q_rad: np.ndarray) -> list[str]:
    """``"joint 3 = 85.0 deg > +70 deg"`` for each axis of ``q_rad`` (6,) outside its range."""
    out = []
    for k, (v, lo, hi) in enumerate(zip(q_rad, _LOWER, _UPPER, strict=True), start=1):
        if v < lo - _LIMIT_TOL_RAD:
            out.append(f"joint {k} = {math.degrees(v):.1f} deg < {AXES[k - 1].lower_deg:+g} deg")
        elif v > hi + _LIMIT_TOL_RAD:
            out.append(f"joint {k} = {math.degrees(v):.1f} deg > {AXES[k - 1].upper_deg:+g} deg")
    return out


def branch_solutions(flange_pose: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
    """The configurations ``(K, 6)``, K <= 8, whose flange pose is ``flange_pose``, limits
    ignored: axis 1 towards or away from the wrist centre x elbow up or down x wrist flip,
    every angle in (-pi, pi].

    ``q_ref`` (default zero) fills the free angle at a singularity (axis 1 with the wrist
    centre on the axis-1 line, axis 4 with axis 5 at zero). Raises :class:`UnreachablePose`.
    """
    q_ref = np.zeros(6) if q_ref is None else np.asarray(q_ref, dtype=float)
    r_target, p_target = flange_pose[:3, :3], flange_pose[:3, 3]
    p_wrist = p_target - _D6 * r_target[:, 2]  # tool0 z is the flange normal
    r06 = r_target @ DH6_TO_TOOL0[:3, :3].T
    solutions = []
    for q1, q2, q3 in _arm_solutions(p_wrist, q_ref):
        t03 = np.eye(4)
        for i, theta in enumerate(abb_to_dh(np.array([q1, q2, q3, 0.0, 0.0, 0.0]))[:3]):
            t03 = t03 @ dh_transform(DH_A_M[i], DH_ALPHA_RAD[i], DH_D_M[i], theta)
        for q4, q5, q6 in _wrist_solutions(t03[:3, :3].T @ r06, float(q_ref[3])):
            q = np.array([q1, q2, q3, *_wrap(np.array([q4, q5, q6]))])
            fk = forward_kinematics(q)
            if (np.linalg.norm(fk[:3, 3] - p_target) < _FK_CHECK_M
                    and rotation_angle_rad(fk[:3, :3], r_target) < _FK_CHECK_M):
                solutions.append(q)
    if not solutions:
        return np.empty((0, 6))
    return np.unique(np.round(np.array(solutions), 12), axis=0)


def all_ik_solutions(flange_pose: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
    """:func:`branch_solutions` with every whole-turn variant of axis 6 inside its
    +-400 deg range (two or three per branch), limits of axes 1-5 ignored."""
    branches = branch_solutions(flange_pose, q_ref)
    if len(branches) == 0:
        return branches
    return np.array([v for q in branches for v in _joint6_turns(q)])


def within_limits(q_rad: np.ndarray) -> np.ndarray:
    """Whether each configuration of ``q_rad`` (..., 6) is inside every axis range."""
    q = np.asarray(q_rad)
    return np.all((q >= _LOWER - _LIMIT_TOL_RAD) & (q <= _UPPER + _LIMIT_TOL_RAD), axis=-1)


def ik_solutions(flange_pose: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
    """Every configuration ``(K, 6)`` inside the axis ranges reaching ``flange_pose`` (all
    branches, all axis-6 turns); raises
    :class:`UnreachablePose` or, when solutions exist only outside the ranges,
    :class:`OutsideJointLimits` listing which joint leaves which limit in each."""
    branches = branch_solutions(flange_pose, q_ref)
    if len(branches) == 0:
        raise UnreachablePose("position in reach but no orientation solution: the wrist "
                              "would need axis 5 at 180 deg")
    raw = np.array([v for q in branches for v in _joint6_turns(q)])
    inside = raw[within_limits(raw)]
    if len(inside) == 0:
        reasons = "; ".join(
            f"solution {k + 1} ({np.array2string(np.degrees(q), precision=1)} deg): "
            + ", ".join(limit_violations(q)) for k, q in enumerate(branches))
        raise OutsideJointLimits(f"the pose is reached only outside the joint limits "
                                 f"({len(branches)} solutions): {reasons}")
    return inside


def joint_distance(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Weighted joint distance: ``sqrt(sum(((q_a - q_b) / v_max)^2))``, the axis moves in
    seconds at full speed, so a slow big axis counts more than a fast wrist axis."""
    return np.linalg.norm((np.asarray(q_a) - np.asarray(q_b)) / _VMAX, axis=-1)


def inverse_kinematics(pose: np.ndarray, q_current: np.ndarray,
                       tool: np.ndarray | None = None) -> np.ndarray:
    """The configuration (6,) nearest ``q_current`` (:func:`joint_distance`) inside the
    limits that puts ``tool`` (a transform in ``tool0``; default ``tool0`` itself) at
    ``pose``.

    Parameters
    ----------
    pose : ndarray (4, 4)
        Target pose of the tool in the base frame.
    q_current : ndarray (6,)
        The current axis angles (radians); also fills the free angle at singularities.
    tool : ndarray (4, 4), optional
        The tool frame in ``tool0``, e.g. :data:`TOOL0_TO_TCP`.

    Returns
    -------
    ndarray (6,)
        Axis angles in radians (ABB convention).

    Raises
    ------
    UnreachablePose, OutsideJointLimits
    """
    flange = pose if tool is None else pose @ np.linalg.inv(tool)
    solutions = ik_solutions(flange, q_current)
    return solutions[int(np.argmin(joint_distance(solutions, q_current)))]
