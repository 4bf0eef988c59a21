"""The generated URDF against the numpy kinematics: pybullet's own link states of the
generated model at random configurations equal the DH forward kinematics (which checks the
signs and offsets of the DH mapping), and the model carries the spec's limits."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from system.robot.irb120_spec import AXES, GRIPPER, joint_limits_rad
from system.robot.kinematics import (
    camera_pose,
    forward_kinematics,
    link5_pose,
    rotation_angle_rad,
    tcp_pose,
)
from system.robot.urdf import irb120_urdf, write_irb120_urdf


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    path = write_irb120_urdf(tmp_path_factory.mktemp("urdf") / "irb120.urdf")
    client = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
    infos = [pb.getJointInfo(body, j, physicsClientId=client)
             for j in range(pb.getNumJoints(body, physicsClientId=client))]
    yield client, body, {i[12].decode(): i for i in infos}
    pb.disconnect(client)


def link_pose(client: int, body: int, link: int) -> np.ndarray:
    s = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
    pose = np.eye(4)
    pose[:3, :3] = np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
    pose[:3, 3] = s[4]
    return pose


def test_pybullet_link_states_equal_the_dh_forward_kinematics(arm):
    client, body, links = arm
    lower, upper = joint_limits_rad()
    rng = np.random.default_rng(11)
    frames = {"tool0": forward_kinematics, "tcp": tcp_pose, "link_5": link5_pose,
              "camera": camera_pose}
    for _ in range(50):
        q = rng.uniform(lower, upper)
        for k in range(6):
            pb.resetJointState(body, links[f"link_{k + 1}"][0], q[k], physicsClientId=client)
        for name, fk in frames.items():
            ours, theirs = fk(q), link_pose(client, body, links[name][0])
            assert np.linalg.norm(ours[:3, 3] - theirs[:3, 3]) < 1e-6, name  # float32 inside
            assert rotation_angle_rad(ours[:3, :3], theirs[:3, :3]) < 1e-6, name


def test_joints_carry_the_spec_ranges_and_speeds(arm):
    client, body, links = arm
    for k, axis in enumerate(AXES, start=1):
        info = links[f"link_{k}"]
        assert info[1].decode() == axis.name and info[2] == pb.JOINT_REVOLUTE
        assert math.degrees(info[8]) == pytest.approx(axis.lower_deg)
        assert math.degrees(info[9]) == pytest.approx(axis.upper_deg)
        assert math.degrees(info[11]) == pytest.approx(axis.max_speed_deg_s)
    for name in ("finger_left", "finger_right"):
        assert links[name][2] == pb.JOINT_PRISMATIC
        assert links[name][9] * 2 == pytest.approx(GRIPPER.max_opening_m)  # 85 mm together


def test_written_urdf_is_the_generated_text_and_no_temporary_file_remains(tmp_path):
    path = write_irb120_urdf(tmp_path / "arm.urdf")
    assert path.read_text() == irb120_urdf()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.urdf"]
