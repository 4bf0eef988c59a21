"""The IRB 120 with its gripper and camera as a URDF, generated from
:mod:`system.robot.irb120_spec` (no downloaded model files).

Link frames follow the ABB convention: every link frame is parallel to the base frame at the
zero configuration, joint ``joint_k`` turns about ABB's axis k (base +z, +y, +y, +x, +y, +x at
zero), so pybullet's joint positions are ABB axis angles. Fixed frames: ``tool0`` (ABB's flange
frame, z out of the flange), ``tcp`` (between the pads), ``camera`` (optical frame on link 5).
Collision shapes are boxes and cylinders; pybullet's default leaves self-collision off.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from scipy.spatial.transform import Rotation

from bcirun.files import atomic_write_text
from system.robot.irb120_spec import AXES, CAMERA_MOUNT, GEOMETRY, GRIPPER
from system.robot.kinematics import LINK5_TO_CAMERA, TOOL0_TO_TCP

ARM_JOINTS = tuple(a.name for a in AXES)
FINGER_JOINTS = ("finger_left", "finger_right")
LINKS = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "tool0",
         "gripper", "finger_left", "finger_right", "tcp", "camera")
_ORANGE, _GREY, _BLACK = "0.95 0.45 0.1 1", "0.6 0.6 0.6 1", "0.1 0.1 0.1 1"


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _origin(parent: ET.Element, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _inertial(link: ET.Element, mass_kg: float, box_m, xyz=(0, 0, 0)) -> None:
    """A solid box's inertia (the link's shape is close enough for a position-controlled
    arm)."""
    x, y, z = box_m
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, xyz)
    ET.SubElement(inertial, "mass", value=f"{mass_kg:.9g}")
    ixx, iyy, izz = (mass_kg / 12 * (y * y + z * z), mass_kg / 12 * (x * x + z * z),
                     mass_kg / 12 * (x * x + y * y))
    ET.SubElement(inertial, "inertia", ixx=f"{ixx:.9g}", ixy="0", ixz="0", iyy=f"{iyy:.9g}",
                  iyz="0", izz=f"{izz:.9g}")


def _shape(link: ET.Element, geometry: tuple, rgba: str, xyz=(0, 0, 0), rpy=(0, 0, 0),
           collide: bool = True) -> None:
    """Visual (and collision) ``("box", (x, y, z))`` or ``("cylinder", radius, length)``."""
    for tag in ("visual", "collision") if collide else ("visual",):
        el = ET.SubElement(link, tag)
        _origin(el, xyz, rpy)
        geom = ET.SubElement(el, "geometry")
        if geometry[0] == "box":
            ET.SubElement(geom, "box", size=_vec(geometry[1]))
        else:
            ET.SubElement(geom, "cylinder", radius=f"{geometry[1]:.9g}",
                          length=f"{geometry[2]:.9g}")
        if tag == "visual":
            ET.SubElement(ET.SubElement(el, "material", name=f"c{rgba}"), "color", rgba=rgba)


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str, xyz=(0, 0, 0),
           rpy=(0, 0, 0), axis=None, limit: dict | None = None) -> None:
    j = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)
    _origin(j, xyz, rpy)
    if axis is not None:
        ET.SubElement(j, "axis", xyz=_vec(axis))
    if limit is not None:
        ET.SubElement(j, "limit", **{k: f"{v:.9g}" for k, v in limit.items()})


def irb120_urdf() -> str:
    """The URDF text of the arm, gripper and camera."""
    g, grip = GEOMETRY, GRIPPER
    robot = ET.Element("robot", name="abb_irb120")
    links = {name: ET.SubElement(robot, "link", name=name) for name in LINKS}
    cyl_x = (0.0, math.pi / 2, 0.0)  # a URDF cylinder lies along z; this turns it along x
    base_mass = g.robot_mass_kg - sum(a.link_mass_kg for a in AXES)
    h1 = g.base_to_axis2_m
    # body shapes: (geometry, centre, rpy) in each link frame, sized to the dimension drawing
    _shape(links["base_link"], ("box", (0.18, 0.18, 0.10)), _GREY, (0, 0, 0.05))
    _inertial(links["base_link"], base_mass, (0.18, 0.18, 0.10), (0, 0, 0.05))
    _shape(links["link_1"], ("cylinder", 0.07, h1 - 0.10), _ORANGE, (0, 0, (h1 + 0.10) / 2))
    _shape(links["link_2"], ("box", (0.07, 0.09, g.upper_arm_m + 0.06)), _ORANGE,
           (0, 0, g.upper_arm_m / 2))
    _shape(links["link_3"], ("box", (0.09, 0.09, 0.12)), _ORANGE,
           (0, 0, g.forearm_offset_m / 2))
    _shape(links["link_4"], ("cylinder", 0.035, g.forearm_m - 0.08), _ORANGE,
           (g.forearm_m / 2, 0, 0), cyl_x)
    _shape(links["link_5"], ("box", (0.085, 0.06, 0.05)), _ORANGE, (0.0175, 0, 0))
    _shape(links["link_6"], ("cylinder", 0.02, 0.012), _GREY, (-0.006, 0, 0), cyl_x)
    for k, (name, box, centre) in enumerate((
            ("link_1", (0.14, 0.14, h1 - 0.10), (0, 0, (h1 + 0.10) / 2)),
            ("link_2", (0.07, 0.09, g.upper_arm_m), (0, 0, g.upper_arm_m / 2)),
            ("link_3", (0.09, 0.09, 0.12), (0, 0, g.forearm_offset_m / 2)),
            ("link_4", (g.forearm_m - 0.08, 0.07, 0.07), (g.forearm_m / 2, 0, 0)),
            ("link_5", (0.085, 0.06, 0.05), (0.0175, 0, 0)),
            ("link_6", (0.012, 0.04, 0.04), (-0.006, 0, 0)))):
        _inertial(links[name], AXES[k].link_mass_kg, box, centre)
    # joints: ABB axis k at its place on the dimension drawing
    places = ((0, 0, 0), (0, 0, h1), (0, 0, g.upper_arm_m), (0, 0, g.forearm_offset_m),
              (g.forearm_m, 0, 0), (g.wrist_to_flange_m, 0, 0))
    axes = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0))
    parents = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5")
    for a, place, axis, parent, k in zip(AXES, places, axes, parents, range(6), strict=True):
        _joint(robot, a.name, "revolute", parent, f"link_{k + 1}", place, axis=axis,
               limit={"lower": math.radians(a.lower_deg), "upper": math.radians(a.upper_deg),
                      "velocity": math.radians(a.max_speed_deg_s), "effort": a.max_torque_nm})
    _joint(robot, "tool0_joint", "fixed", "link_6", "tool0", rpy=(0, math.pi / 2, 0))
    # gripper: body on the flange, two pads sliding along tool0 y, closing towards the axis
    body = (grip.body_width_m, grip.max_opening_m + 2 * grip.plates.plate_depth_m + 0.01,
            grip.body_length_m)
    _joint(robot, "gripper_joint", "fixed", "tool0", "gripper")
    _shape(links["gripper"], ("box", body), _BLACK, (0, 0, grip.body_length_m / 2))
    _inertial(links["gripper"], grip.body_mass_kg, body, (0, 0, grip.body_length_m / 2))
    pad = (grip.plates.plate_height_m, grip.plates.plate_depth_m, grip.finger_length_m)
    for name, side in zip(FINGER_JOINTS, (1.0, -1.0), strict=True):
        centre = (0, side * pad[1] / 2, pad[2] / 2)  # the pad's inner face is the link origin
        _joint(robot, name, "prismatic", "gripper", name, (0, 0, grip.body_length_m),
               axis=(0, side, 0), limit={"lower": 0.0, "upper": grip.max_opening_m / 2,
                                         "velocity": grip.finger_speed_m_s,
                                         "effort": grip.finger_force_n})
        _shape(links[name], ("box", pad), _GREY, centre)
        _inertial(links[name], grip.finger_mass_kg, pad, centre)
    _joint(robot, "tcp_joint", "fixed", "tool0", "tcp", TOOL0_TO_TCP[:3, 3])
    cam_rpy = Rotation.from_matrix(LINK5_TO_CAMERA[:3, :3]).as_euler("xyz")  # URDF rpy
    _joint(robot, "camera_joint", "fixed", "link_5", "camera", LINK5_TO_CAMERA[:3, 3], cam_rpy)
    size = CAMERA_MOUNT.size_m
    _shape(links["camera"], ("box", size), _BLACK, (0, 0, -size[2] / 2))
    _inertial(links["camera"], CAMERA_MOUNT.mass_kg, size, (0, 0, -size[2] / 2))
    for name in ("tool0", "tcp"):  # frames only; pybullet wants a mass on every link
        _inertial(links[name], 1e-4, (0.001, 0.001, 0.001))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_irb120_urdf(path: str | os.PathLike[str]) -> Path:
    """Write :func:`irb120_urdf` to ``path`` atomically; returns the path."""
    return atomic_write_text(path, irb120_urdf())

