"""The arm's poses in a grasp trial (thesis 4.3.3), in the robot's base frame.

* :func:`aim_camera`: the pan (axis 1) and tilt (axis 5) that put a point on the camera's
  optical axis, the rest of the arm in the observation posture; it stands in for the
  subject's MI-driven pan and tilt (Fig. 4.6) that bring the target into view;
* :func:`look_down_pose`: stage 1, the TCP ``delta_z`` above the target's centroid with the
  camera tilted to look down, and :func:`look_down_ik` its configuration;
* :func:`grasp_pose`: the gripper's approach straight down the table's normal, rotated
  about it so that the plates close along a given horizontal direction.

The tool frame is ABB's ``tool0`` moved to the TCP (:data:`system.robot.kinematics.
TOOL0_TO_TCP`): z the approach axis, y the direction the plates slide along. On link 5 the
camera looks along the approach axis from 0.11 m "above" it (link-5 z); at axis 6 = 0 that
side is tool -x.
"""

from __future__ import annotations

import numpy as np

from system.robot.errors import RobotError
from system.robot.irb120_spec import AXES, GEOMETRY
from system.robot.kinematics import (
    LINK5_TO_CAMERA,
    TOOL0_TO_TCP,
    camera_pose,
    homogeneous,
    ik_solutions,
    inverse_kinematics,
    joint_distance,
)

#: Axes 2-4 and 6 of the observation posture: upper arm vertical, forearm horizontal.
OBSERVATION_Q_RAD = np.zeros(6)
_Z = np.array([0.0, 0.0, 1.0])
CAMERA_SIDE_TOL_M = 0.01


def _radial(point: np.ndarray) -> np.ndarray:
    """The horizontal unit vector from axis 1 towards ``point`` (x if it is on the axis)."""
    r = np.array([point[0], point[1], 0.0])
    n = np.linalg.norm(r)
    return r / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def aim_camera(point_m: np.ndarray, posture_q_rad: np.ndarray = OBSERVATION_Q_RAD,
               step_deg: float = 0.25) -> np.ndarray:
    """Axis angles (6,) with axis 1 turned towards ``point_m`` (base frame) and axis 5 tilted
    so that the camera's optical axis passes closest to it (a search over axis 5's range in
    ``step_deg`` steps); axes 2-4 and 6 from ``posture_q_rad``."""
    p = np.asarray(point_m, dtype=float)
    q = np.array(posture_q_rad, dtype=float)
    q[0] = np.arctan2(p[1], p[0])
    best, best_err = q.copy(), np.inf
    for q5 in np.radians(np.arange(AXES[4].lower_deg, AXES[4].upper_deg + 1e-9, step_deg)):
        q[4] = q5
        cam = camera_pose(q)
        ray = p - cam[:3, 3]
        err = np.arccos(np.clip(ray @ cam[:3, 2] / np.linalg.norm(ray), -1.0, 1.0))
        if err < best_err:
            best, best_err = q.copy(), err
    return best


def look_down_pose(centroid_m: np.ndarray, delta_z_m: float, tilt_rad: float) -> np.ndarray:
    """Stage 1 of 4.3.3: the TCP pose ``delta_z_m`` above ``centroid_m`` (base frame), the
    approach axis tilted ``tilt_rad`` from straight down back towards axis 1, so that the
    camera (on the far side of the approach axis) looks down at the centroid.

    With ``r`` the horizontal direction from axis 1 to the centroid, the approach axis is
    ``a = -cos(tilt) z - sin(tilt) r`` and link 5's "up" (the camera's side)
    ``u = cos(tilt) r - sin(tilt) z``; the tool frame (at axis 6 = 0) has x = -u,
    y = u x a, z = a.
    """
    c = np.asarray(centroid_m, dtype=float)
    r = _radial(c)
    a = -np.cos(tilt_rad) * _Z - np.sin(tilt_rad) * r
    u = np.cos(tilt_rad) * r - np.sin(tilt_rad) * _Z
    rotation = np.column_stack([-u, np.cross(u, a), a])
    return homogeneous(rotation, c + delta_z_m * _Z)


def look_down_ik(centroid_m: np.ndarray, delta_z_m: float, tilt_rad: float,
                 q_ref_rad: np.ndarray) -> np.ndarray:
    """The configuration of :func:`look_down_pose` with the camera on the far side of the
    approach axis (where the pose puts it), nearest ``q_ref_rad``.

    The pose fixes ``tool0``, not link 5: the wrist-flipped solution reaches the same pose
    with the camera on the other side, looking away from the target. Of the solutions inside
    the limits, those whose camera lies within ``CAMERA_SIDE_TOL_M`` of the designed place are
    kept; if none is, the nearest of all. Raises
    :class:`~system.robot.errors.RobotError` if the pose is unreachable."""
    pose = look_down_pose(centroid_m, delta_z_m, tilt_rad)
    solutions = ik_solutions(pose @ np.linalg.inv(TOOL0_TO_TCP), q_ref_rad)
    a, u = pose[:3, 2], -pose[:3, 0]
    wanted = (pose[:3, 3] - (TOOL0_TO_TCP[2, 3] + GEOMETRY.wrist_to_flange_m) * a
              + LINK5_TO_CAMERA[0, 3] * a + LINK5_TO_CAMERA[2, 3] * u)
    near = np.array([np.linalg.norm(camera_pose(q)[:3, 3] - wanted) < CAMERA_SIDE_TOL_M
                     for q in solutions])
    pool = solutions[near] if near.any() else solutions
    return pool[int(np.argmin(joint_distance(pool, q_ref_rad)))]


def grasp_pose(tcp_m: np.ndarray, closing_dir: np.ndarray) -> np.ndarray:
    """The TCP pose at ``tcp_m`` approaching straight down, the plates closing along the
    horizontal unit vector ``closing_dir`` (tool y); tool x = y x z."""
    y = np.asarray(closing_dir, dtype=float)
    z = -_Z
    return homogeneous(np.column_stack([np.cross(y, z), y, z]), np.asarray(tcp_m, dtype=float))


def grasp_ik(tcp_m: np.ndarray, closing_dir: np.ndarray, q_ref_rad: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The configuration nearest ``q_ref_rad`` putting the TCP at ``tcp_m`` with the plates
    closing along ``closing_dir`` or its opposite (the plates are symmetric, so both are the
    same grasp: the nearer in joint space is taken). Returns it and the closing direction
    used; raises :class:`~system.robot.errors.RobotError` if neither is reachable."""
    found, first_error = [], None
    for d in (np.asarray(closing_dir, dtype=float), -np.asarray(closing_dir, dtype=float)):
        try:
            found.append((inverse_kinematics(grasp_pose(tcp_m, d), q_ref_rad, TOOL0_TO_TCP), d))
        except RobotError as err:
            first_error = first_error or err
    if not found:
        assert first_error is not None
        raise first_error
    return min(found, key=lambda f: float(joint_distance(f[0], q_ref_rad)))
