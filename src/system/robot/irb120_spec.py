"""Every number of the simulated ABB IRB 120 with its source, in one table.

Manufacturer's numbers come from ABB's *Product specification IRB 120* (document
3HAC035960-001): the axis working ranges and maximum speeds ("Robot motion"), the dimension
drawing (link lengths), handling capacity (3 kg) and reach (0.58 m). Numbers marked
``PROJECT`` are choices of this project (the gripper body, the camera mount, how the 25 kg is
shared among the links, motor torques for the simulation); the gripper's stroke and plate
sizes are the ones the grasp data of :mod:`oognet.sim.antipodal` assumes.

Angles are in degrees here, the edge where people read them; the code works in radians
(:func:`joint_limits_rad`, :func:`max_speeds_rad_s`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from oognet.sim.antipodal import ParallelGripper

ABB_SPEC = "ABB Product specification IRB 120, document 3HAC035960-001"
PROJECT = "project choice"


@dataclass(frozen=True)
class AxisSpec:
    """One revolute axis: working range (deg), maximum speed (deg/s), the acceleration the
    planner allows (deg/s^2), simulation motor torque (N m) and mass of the link it moves
    (kg)."""

    name: str
    lower_deg: float
    upper_deg: float
    max_speed_deg_s: float
    max_accel_deg_s2: float  # PROJECT: ABB publishes no axis accelerations
    max_torque_nm: float  # PROJECT: a pybullet motor limit, not an ABB figure
    link_mass_kg: float  # PROJECT: the spec gives only the robot's 25 kg total


#: Axes 1-6 (ABB "Robot motion" table); source of range and speed: :data:`ABB_SPEC`.
AXES: tuple[AxisSpec, ...] = (
    AxisSpec("joint_1", -165.0, 165.0, 250.0, 1000.0, 300.0, 6.0),
    AxisSpec("joint_2", -110.0, 110.0, 250.0, 1000.0, 300.0, 4.0),
    AxisSpec("joint_3", -110.0, 70.0, 250.0, 1000.0, 150.0, 3.0),
    AxisSpec("joint_4", -160.0, 160.0, 320.0, 1500.0, 40.0, 2.0),
    AxisSpec("joint_5", -120.0, 120.0, 320.0, 1500.0, 40.0, 1.0),
    AxisSpec("joint_6", -400.0, 400.0, 420.0, 2000.0, 20.0, 0.2),
)


@dataclass(frozen=True)
class LinkGeometry:
    """Lengths of the dimension drawing, metres (source: :data:`ABB_SPEC`).

    At the zero of every axis (upper arm vertical, forearm horizontal along base +x):
    axis 2 lies ``base_to_axis2_m`` above the base plane on the axis-1 line, axis 3
    ``upper_arm_m`` above axis 2, the forearm (axis 4) line ``forearm_offset_m`` above axis 3,
    the wrist centre (axes 4, 5, 6 intersect) ``forearm_m`` forward along it, and the flange
    ``wrist_to_flange_m`` beyond the wrist centre.
    """

    base_to_axis2_m: float = 0.290
    upper_arm_m: float = 0.270
    forearm_offset_m: float = 0.070
    forearm_m: float = 0.302
    wrist_to_flange_m: float = 0.072
    reach_m: float = 0.580  # wrist centre's reach from axis 1, ABB's "reach" figure
    payload_kg: float = 3.0
    robot_mass_kg: float = 25.0


GEOMETRY = LinkGeometry()


@dataclass(frozen=True)
class GripperSpec:
    """A parallel-plate gripper on the flange (``PROJECT`` body; stroke and plates from the
    grasp data's :class:`~oognet.sim.antipodal.ParallelGripper`), metres and kilograms."""

    plates: ParallelGripper = ParallelGripper()
    body_length_m: float = 0.040  # flange to the fingers' root, along the approach axis
    body_width_m: float = 0.040  # across the closing direction
    finger_length_m: float = 0.050
    body_mass_kg: float = 0.4
    finger_mass_kg: float = 0.05
    finger_force_n: float = 40.0
    finger_speed_m_s: float = 0.1

    @property
    def max_opening_m(self) -> float:
        return self.plates.max_opening_m

    @property
    def tcp_m(self) -> float:
        """Tool centre point on the approach axis from the flange: the middle of the pads."""
        return self.body_length_m + self.finger_length_m / 2


GRIPPER = GripperSpec()


@dataclass(frozen=True)
class CameraMount:
    """The Kinect-like RGB-D camera on link 5 (thesis 4.2; ``PROJECT`` placement).

    Position in the link-5 frame (parallel to the base frame at the zero configuration, origin
    at the wrist centre): ``forward_m`` along the approach axis and ``above_m`` above it. The
    optical axis is parallel to the approach axis, image right is base -y and image down base
    -z at the zero configuration, so axis 1 pans and axis 5 tilts the view. The gripper stays
    out of the picture at any axis-6 angle and opening: a fully open plate turned towards the
    camera is 30 deg below the optical axis at its tip, the half vertical field of view is
    24.6 deg.
    """

    forward_m: float = 0.060
    above_m: float = 0.110
    size_m: tuple[float, float, float] = (0.28, 0.04, 0.06)  # width, height, depth of the body
    mass_kg: float = 0.44


CAMERA_MOUNT = CameraMount()


def joint_limits_rad() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper axis limits ``(6,)`` in radians."""
    return (np.radians([a.lower_deg for a in AXES]), np.radians([a.upper_deg for a in AXES]))


def max_speeds_rad_s() -> np.ndarray:
    """Maximum axis speeds ``(6,)`` in rad/s."""
    return np.radians([a.max_speed_deg_s for a in AXES])


def max_accels_rad_s2() -> np.ndarray:
    """The planner's axis accelerations ``(6,)`` in rad/s^2 (``PROJECT``)."""
    return np.radians([a.max_accel_deg_s2 for a in AXES])
