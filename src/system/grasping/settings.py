"""The work cell and the named parameters of a grasp trial (thesis 4.3.3, 4.7.3).

The set-up follows 4.7.3's "Physical Evaluation": the arm stands beside a table with the
generator's objects on it, the Kinect-like camera on link 5 is panned (axis 1) and tilted
(axis 5) to see the target, the arm moves to ``delta_z_m`` above the target's centroid with
the camera tilted to look down, and grasps from there. Lengths are metres, angles radians
unless a name says ``_deg``; the table plane is the world's z = 0, which is also the base
plane, so the table lies at z = 0 in the base frame too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from oognet.sim.scene import WORKSPACE_HALF_M


@dataclass(frozen=True)
class Workcell:
    """Where the robot stands with respect to the generator's drop area.

    The drop area of :mod:`oognet.sim.scene` is the rectangle ``|x| <= 0.22, |y| <= 0.16``
    around the world origin on the table (z = 0). The base stands on a ``pedestal_m`` high
    block beside the long side, ``base_offset_m`` from the area's centre, facing it (base x
    along world +y): 4.7.3's arm "positioned a fixed distance above a plane surface". Every
    point of the area is then 0.14-0.51 m from axis 1, and both the look-down pose of
    :class:`TrialSettings` and a top-down grasp at the table reach all of it inside the
    joint ranges (a test checks a grid over the area). Without the pedestal the forearm
    cannot fold down to the near edge (axis 3 would pass +70 deg) and the look-down pose
    misses the far corners.
    """

    base_offset_m: float = 0.30
    pedestal_m: float = 0.10
    pedestal_half_m: tuple[float, float] = (0.10, 0.10)

    @property
    def base_position_m(self) -> tuple[float, float, float]:
        return (0.0, -self.base_offset_m, self.pedestal_m)

    @property
    def base_yaw_rad(self) -> float:
        return math.pi / 2

    @property
    def table_z_m(self) -> float:
        """The table plane's height in the base frame."""
        return -self.pedestal_m

    @property
    def workspace_half_m(self) -> tuple[float, float]:
        return WORKSPACE_HALF_M

    def _rotation(self) -> np.ndarray:
        c, s = math.cos(self.base_yaw_rad), math.sin(self.base_yaw_rad)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def world_to_base(self, points_world: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` in the base frame."""
        p = np.asarray(points_world, dtype=float) - np.array(self.base_position_m)
        return p @ self._rotation()

    def base_to_world(self, points_base: np.ndarray) -> np.ndarray:
        """Base-frame points ``(..., 3)`` in the world."""
        return (np.asarray(points_base, dtype=float) @ self._rotation().T
                + np.array(self.base_position_m))


@dataclass(frozen=True)
class TrialSettings:
    """The named parameters of one grasp trial.

    * ``delta_z_m``: stage 1 puts the TCP this far above the target's 3-D centroid
      (4.3.3's ``(x, y, z - delta_z)``, with z up here);
    * ``look_down_tilt_deg``: there the approach axis, and with it the camera's optical axis,
      is tilted this far from straight down, back towards the base (4.3.3: "tilted downwards
      ... in a fixed angular offset with the vertical"). The camera sits 0.11 m beside the
      approach axis on the far side, so with ``sin(tilt) = 0.11 / delta_z`` it looks
      straight at the centroid: 15 deg at 0.40 m puts the target near the image centre with
      the table 0.46 m from the camera, beyond the Kinect's 0.4 m minimum range;
    * ``pregrasp_m``: the pre-grasp pose is this far above the grasp point along the
      approach axis; from there the gripper goes straight down in ``approach_step_m`` steps;
    * ``grasp_depth_m``: the TCP (the middle of the pads) goes this far below the surface
      point seen at the rectangle's centre, but the finger tips stay
      ``fingertip_clearance_m`` above the table;
    * ``stroke_tolerance_m``: a rectangle up to this much wider than the 85 mm stroke is
      clipped to it; a wider one is refused ("no grasp");
    * ``lift_m``, ``success_rise_m``, ``hold_s``: after closing, the gripper lifts by
      ``lift_m``; the grasp succeeds if the target is then ``success_rise_m`` above its rest
      height and still is after ``hold_s`` of simulated holding;
    * ``speed_fraction`` of the maximum axis speeds for free motions,
      ``approach_speed_fraction`` for the approach and the lift.
    """

    delta_z_m: float = 0.40
    look_down_tilt_deg: float = 15.0
    pregrasp_m: float = 0.10
    approach_step_m: float = 0.01
    grasp_depth_m: float = 0.02
    fingertip_clearance_m: float = 0.003
    stroke_tolerance_m: float = 0.005
    lift_m: float = 0.10
    success_rise_m: float = 0.05
    hold_s: float = 1.0
    speed_fraction: float = 0.5
    approach_speed_fraction: float = 0.1

    @property
    def look_down_tilt_rad(self) -> float:
        return math.radians(self.look_down_tilt_deg)
