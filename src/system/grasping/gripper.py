"""A grasp rectangle (eq. 4.7, Fig. 4.4) as a gripper configuration in the base frame
(thesis 4.3.3): "the coordinates of the center of the grasp rectangle ... is chosen as the
grasping point. The gripper opening is fixed according to the rectangle width. ... the
orientation of the grasp rectangle determines the rotation of the gripper about the normal".

* centre + depth -> the grasp point: the rectangle's centre pixel back-projected with the
  depth seen there (eq. 4.4);
* theta -> the closing direction: the rays through the two ends of the opening meet the
  horizontal plane of the highest surface inside the rectangle (the 95th percentile of the
  heights seen there: the object's outline seen from above has the scale of its top, and
  the centre alone may look into a mug); their difference is the
  horizontal direction the plates close along, i.e. the gripper's rotation about its
  (vertical) approach axis;
* w -> the opening: the distance of those two points (clipped to the 85 mm stroke, a
  rectangle wider than the stroke by more than the tolerance refused);
* h -> the plate depth: the same along the rectangle's other side, the extent across the
  closing direction the rectangle asks of the plates. The plates are fixed (20 mm,
  :class:`oognet.sim.antipodal.ParallelGripper`), so it is recorded, not actuated.

The TCP (the middle of the pads) goes ``grasp_depth_m`` below the grasp point, but no lower
than the finger tips ``fingertip_clearance_m`` above the table, and no lower than keeps the
gripper's body (half a finger above the TCP) ``BODY_CLEARANCE_M`` above the highest surface
under the gripper's footprint (the highest point seen there). The plates
open ``OPENING_MARGIN_M`` wider than w on each side, as far as the stroke allows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from oognet.sim.camera import RGBDFrame
from system.grasping.perception import mask_depth_m
from system.grasping.settings import TrialSettings
from system.robot.camera import camera_to_base, pixel_to_camera
from system.robot.irb120_spec import GRIPPER

BODY_CLEARANCE_M = 0.005
OPENING_MARGIN_M = 0.005  # the plates open this much wider than w on each side (stroke allowing)
#: What the gripper covers seen from above: along the closing direction the body (stroke,
#: plates and 10 mm), across it the body's 40 mm.
GRIPPER_FOOTPRINT_M = (GRIPPER.max_opening_m + 2 * GRIPPER.plates.plate_depth_m + 0.01,
                       GRIPPER.body_width_m)


class NoGrasp(Exception):
    """The rectangle gives no gripper configuration (too wide, or no depth at its centre)."""


@dataclass(frozen=True)
class GripperConfiguration:
    """Where and how the gripper grasps, base frame: ``point_m`` the surface point at the
    rectangle's centre, ``tcp_m`` where the TCP goes, ``closing_dir`` the horizontal unit
    vector the plates close along, ``opening_m`` the commanded opening, ``width_m`` and
    ``plate_m`` the rectangle's w and h in metres."""

    point_m: np.ndarray
    tcp_m: np.ndarray
    closing_dir: np.ndarray
    opening_m: float
    width_m: float
    plate_m: float


def ray_on_plane(u_px: float, v_px: float, camera_in_base: np.ndarray,
                 height_m: float) -> np.ndarray:
    """Where the camera ray through pixel ``(u, v)`` (indices) meets the horizontal plane
    ``z = height_m`` of the base frame."""
    direction = camera_in_base[:3, :3] @ pixel_to_camera(u_px, v_px, 1.0)
    origin = camera_in_base[:3, 3]
    if abs(direction[2]) < 1e-9:
        raise NoGrasp("the rectangle's ray runs parallel to the table")
    return origin + direction * (height_m - origin[2]) / direction[2]


def rectangle_pixels(rectangle: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The pixels ``(H, W)`` bool whose centres lie inside the rectangle."""
    x, y, w, h, theta = (float(v) for v in rectangle)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    dx, dy = cols + 0.5 - x, rows + 0.5 - y  # pixel centres in continuous coordinates
    along = dx * math.cos(theta) + dy * math.sin(theta)
    across = -dx * math.sin(theta) + dy * math.cos(theta)
    return (np.abs(along) <= w / 2) & (np.abs(across) <= h / 2)


def gripper_configuration(rectangle: np.ndarray, frame: RGBDFrame, camera_in_base: np.ndarray,
                          table_z_m: float, settings: TrialSettings) -> GripperConfiguration:
    """The configuration of ``rectangle`` ``(x, y, w, h, theta)`` (px, continuous
    coordinates) seen in ``frame`` from ``camera_in_base`` (see the module docstring);
    raises :class:`NoGrasp`."""
    x, y, w, h, theta = (float(v) for v in rectangle)
    u, v = x - 0.5, y - 0.5  # continuous coordinates -> pixel indices
    valid = np.isfinite(frame.depth_m)
    depth = mask_depth_m(valid, frame.depth_m, u, v, window_px=3)
    if not np.isfinite(depth):
        raise NoGrasp(f"no valid depth near the rectangle's centre ({x:.0f}, {y:.0f}) px")
    point = camera_in_base[:3, :3] @ pixel_to_camera(u, v, depth) + camera_in_base[:3, 3]
    inside = rectangle_pixels(rectangle, frame.depth_m.shape) & valid
    rows, cols = np.nonzero(inside)
    if rows.size == 0:
        raise NoGrasp(f"no valid depth inside the rectangle at ({x:.0f}, {y:.0f}) px")
    seen = camera_to_base(pixel_to_camera(cols, rows, frame.depth_m[rows, cols]),
                          camera_in_base)[:, 2]
    top_z = float(np.percentile(seen, 95))  # refined below over the gripper's footprint
    along = np.array([math.cos(theta), math.sin(theta)])
    across = np.array([-math.sin(theta), math.cos(theta)])
    ends = [ray_on_plane(u + s * w / 2 * along[0], v + s * w / 2 * along[1], camera_in_base,
                         top_z) for s in (-1.0, 1.0)]
    sides = [ray_on_plane(u + s * h / 2 * across[0], v + s * h / 2 * across[1],
                          camera_in_base, top_z) for s in (-1.0, 1.0)]
    span = ends[1] - ends[0]
    width = float(np.linalg.norm(span[:2]))
    px_per_m = w / max(width, 1e-9)
    footprint = np.array([x, y, GRIPPER_FOOTPRINT_M[0] * px_per_m,
                          GRIPPER_FOOTPRINT_M[1] * px_per_m, theta])
    under = rectangle_pixels(footprint, frame.depth_m.shape) & valid
    rows, cols = np.nonzero(under | inside)
    top_z = float(np.max(camera_to_base(pixel_to_camera(
        cols, rows, frame.depth_m[rows, cols]), camera_in_base)[:, 2]))
    stroke = GRIPPER.max_opening_m
    if width > stroke + settings.stroke_tolerance_m:
        raise NoGrasp(f"the rectangle is {width * 1000:.0f} mm wide, more than the "
                      f"{stroke * 1000:.0f} mm stroke")
    half_finger = GRIPPER.finger_length_m / 2
    lowest_tcp = max(table_z_m + settings.fingertip_clearance_m + half_finger,
                     top_z + BODY_CLEARANCE_M - half_finger)
    tcp = np.array([point[0], point[1], max(point[2] - settings.grasp_depth_m, lowest_tcp)])
    closing = np.array([span[0], span[1], 0.0]) / max(width, 1e-12)
    return GripperConfiguration(point_m=point, tcp_m=tcp, closing_dir=closing,
                                opening_m=min(width + 2 * OPENING_MARGIN_M, stroke),
                                width_m=width,
                                plate_m=float(np.linalg.norm((sides[1] - sides[0])[:2])))
