"""The camera chain of eqs. 4.3-4.4: a rendered box's mask centroid and depth, back-projected
with the generator's intrinsics and moved to the base frame by the forward kinematics of
link 5, land on the box. The renderer takes the camera pose from pybullet's link state, the
back-projection from the numpy kinematics, so the two are independent."""

from __future__ import annotations

import itertools

import numpy as np
import pybullet as pb
import pybullet_data
import pytest

from oognet.sim.camera import TopDownCamera
from system.robot.camera import INTRINSICS, camera_to_base, pixel_to_camera
from system.robot.kinematics import camera_pose, homogeneous
from system.robot.pybullet_robot import PybulletRobot

CENTROID_TOL_M = 0.003  # the mask centroid's ray meets the box within 3 mm of its target
SURFACE_TOL_M = 0.002  # every mask pixel's point lies within 2 mm of the box's surface


def add_box(client: int, position, half_extents, yaw_rad: float = 0.0) -> int:
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half_extents, physicsClientId=client)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half_extents, rgbaColor=[0.8, 0.2, 0.2, 1],
                               physicsClientId=client)
    return pb.createMultiBody(0, col, vis, basePosition=list(position),
                              baseOrientation=pb.getQuaternionFromEuler([0, 0, yaw_rad]),
                              physicsClientId=client)


def distance_to_box(points_world: np.ndarray, centre, half_extents, yaw_rad: float) -> np.ndarray:
    """Distance (m) of each point to the surface of a box turned by ``yaw_rad`` about z."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    local = (points_world - centre) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    outside = np.maximum(np.abs(local) - half_extents, 0.0)
    inside = np.minimum(np.max(np.abs(local) - half_extents, axis=-1), 0.0)
    return np.linalg.norm(outside, axis=-1) + np.abs(inside)


def mask_centroid(mask: np.ndarray) -> tuple[float, float]:
    """eq. 4.3: the mean column and row of the mask's pixels (as
    ``oognet.detection.object_centroids``, without loading torch for it)."""
    rows, cols = np.nonzero(mask)
    return float(cols.mean()), float(rows.mean())


def to_world(robot: PybulletRobot, points_cam: np.ndarray) -> np.ndarray:
    """eq. 4.4 (camera -> base from the FK of link 5), then the base's place in the world."""
    base = camera_to_base(points_cam, camera_pose(robot.joint_state().q_rad))
    return base @ robot.world_to_base[:3, :3].T + robot.world_to_base[:3, 3]


@pytest.fixture
def world():
    client = pb.connect(pb.DIRECT)
    pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
    pb.loadURDF("plane.urdf", physicsClientId=client)
    yield client
    pb.disconnect(client)


def test_intrinsics_are_the_generators_and_back_projection_is_the_pinhole():
    assert TopDownCamera().k == INTRINSICS  # the scene generator's camera
    # 105 px right of and 52.5 px above the principal point at 1 m: 105/525 = 0.2 m, 0.1 m
    p = pixel_to_camera(INTRINSICS.cx + 105.0, INTRINSICS.cy - 52.5, 1.0)
    np.testing.assert_allclose(p, [0.2, -0.1, 1.0])
    # a camera 0.5 m up looking down with image right = +x: image down is -y
    looking_down = homogeneous(np.diag([1.0, -1.0, -1.0]), [0.1, 0.2, 0.5])
    np.testing.assert_allclose(camera_to_base(p, looking_down), [0.3, 0.3, -0.5])


def test_top_down_box_centroid_maps_to_its_top_face(world):
    robot = PybulletRobot(client=world)
    down = np.array([[0.0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    robot.move_to_pose(homogeneous(down, [0.38, 0.05, 0.48]))  # the gripper's TCP
    cam = robot.camera_in_world()
    half = np.array([0.03, 0.02, 0.01])
    top = np.r_[cam[:2, 3] + [0.04, -0.03], 2 * half[2]]  # off the optical axis
    box = add_box(world, top - [0, 0, half[2]], half)
    frame = robot.camera_frame()
    u, v = mask_centroid(frame.segmentation == box)
    depth = frame.depth_m[round(v), round(u)]  # Kinect-like noisy depth
    assert 0.4 < depth < 0.6  # inside the Kinect's range
    point = to_world(robot, pixel_to_camera(u, v, depth))
    assert np.linalg.norm(point - top) < CENTROID_TOL_M
    robot.close()


def test_panned_and_tilted_view_maps_every_mask_pixel_onto_the_box(world):
    # the box 0.8 m from the base: the camera sees it obliquely, about 60 deg below horizontal
    robot = PybulletRobot(client=world, base_position_m=(-0.75, 0.3, 0.0), base_yaw_rad=0.1)
    centre, half, yaw = np.array([0.0, 0.0, 0.02]), np.array([0.04, 0.025, 0.02]), 0.6
    box = add_box(world, centre, half, yaw)
    # pan (axis 1) and tilt (axis 5) until the box is nearest the image centre (thesis 4.2)
    box_in_base = np.linalg.solve(robot.world_to_base, np.r_[centre, 1.0])[:3]
    best = min(itertools.product(np.radians(np.arange(-60, 1, 2)),
                                 np.radians(np.arange(20, 71, 2))),
               key=lambda pan_tilt: np.linalg.norm(_pixel_of(box_in_base, pan_tilt) - [320, 240]))
    assert np.degrees(best[1]) < 66  # an oblique view, sides of the box in sight
    robot.move_joints(np.array([best[0], 0.0, 0.0, 0.0, best[1], 0.0]))
    frame = robot.camera_frame()
    mask = frame.segmentation == box
    assert mask.sum() > 500
    rows, cols = np.nonzero(mask)
    points = to_world(robot, pixel_to_camera(cols, rows, frame.depth_clean_m[mask]))
    assert np.quantile(distance_to_box(points, centre, half, yaw), 0.99) < SURFACE_TOL_M
    u, v = mask_centroid(mask)
    point = to_world(robot, pixel_to_camera(u, v, frame.depth_m[round(v), round(u)]))
    assert distance_to_box(point[None], centre, half, yaw)[0] < CENTROID_TOL_M
    robot.close()


def _pixel_of(point_base: np.ndarray, pan_tilt) -> np.ndarray:
    """Where the camera sees a base-frame point at axis 1 = pan, axis 5 = tilt."""
    q = np.array([pan_tilt[0], 0.0, 0.0, 0.0, pan_tilt[1], 0.0])
    p = np.linalg.solve(camera_pose(q), np.r_[point_base, 1.0])[:3]
    if p[2] <= 0:
        return np.array([1e9, 1e9])
    return np.array([INTRINSICS.fx * p[0] / p[2] + INTRINSICS.cx,
                     INTRINSICS.fy * p[1] / p[2] + INTRINSICS.cy])


def test_the_gripper_stays_out_of_the_picture():
    robot = PybulletRobot()  # an empty world: only the robot could be seen
    robot.open_gripper(0.085)
    for q6 in np.radians(np.arange(-180, 180, 30)):
        robot.move_joints(np.array([0.0, 0.3, 0.2, 0.0, 1.0, q6]))
        assert not (robot.camera_frame().segmentation >= 0).any()
    robot.close()
