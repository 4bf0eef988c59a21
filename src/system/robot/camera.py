"""Geometry of the arm's RGB-D camera: the generator's intrinsics, pixel + depth to a point in
the camera frame, and the camera-to-base transform of eq. 4.4.

Pixels are in index coordinates (the centre of pixel (0, 0) is (0, 0)), as the intrinsics'
principal point and :func:`oognet.detection.object_centroids` use them; depth is the distance
along the optical axis (what the Kinect and pybullet's depth buffer give).
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from oognet.sim.camera import CameraIntrinsics

#: The scene generator's Kinect v1 intrinsics (its ``TopDownCamera`` default).
INTRINSICS = CameraIntrinsics()


def pixel_to_camera(u_px: np.ndarray, v_px: np.ndarray, depth_m: np.ndarray,
                    k: CameraIntrinsics = INTRINSICS) -> np.ndarray:
    """Back-project pixels ``(u, v)`` with their depths to points ``(..., 3)`` in the optical
    frame (x right, y down, z along the view), metres: the ``(x', y', z')`` of eq. 4.4."""
    z = np.asarray(depth_m, dtype=float)
    x = (np.asarray(u_px, dtype=float) - k.cx) * z / k.fx
    y = (np.asarray(v_px, dtype=float) - k.cy) * z / k.fy
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def camera_to_base(points_cam: np.ndarray, camera_in_base: np.ndarray) -> np.ndarray:
    """Points ``(..., 3)`` from the camera frame to the base frame (eq. 4.4).

    ``camera_in_base`` is the camera pose in the base frame, ``[[R, c], [0, 1]]`` with ``R``
    and ``c`` from the forward kinematics of link 5. Eq. 4.4 writes the same map as
    ``[R 0; 0 1][I c'; 0 1]``, i.e. ``R (p' + c')``, with the offset ``c' = R^T c`` expressed
    in the camera frame; here it is applied as ``R p' + c``.
    """
    r, c = camera_in_base[:3, :3], camera_in_base[:3, 3]
    return np.asarray(points_cam, dtype=float) @ r.T + c


def view_matrix(camera_in_world: np.ndarray) -> list[float]:
    """pybullet's (OpenGL) view matrix for a camera pose ``(4, 4)`` whose optical frame looks
    along its z with image down along its y."""
    eye = camera_in_world[:3, 3]
    forward, down = camera_in_world[:3, 2], camera_in_world[:3, 1]
    return pb.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), (-down).tolist())
