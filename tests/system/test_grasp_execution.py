"""Grasp execution in simulation (thesis 4.3.3): the two stages with the ground-truth
rectangle on a box, a rectangle turned 90 deg, an out-of-reach target, simulator-truth
perception against the box's true pose, the work cell's reach, and the predictors' missing
checkpoints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from system.grasping.perception import (
    SIMULATOR_TRUTH,
    DetectorPerception,
    SimulatorTruth,
    centroid_point,
    select_target,
)
from system.grasping.poses import aim_camera, grasp_ik, look_down_pose
from system.grasping.predictors import (
    FasterRCNNGRConvNet,
    GraspCandidate,
    GroundTruthRectangles,
    OOGNetPredictor,
)
from system.grasping.scene import GraspScene
from system.grasping.settings import TrialSettings, Workcell
from system.grasping.strip import write_frame_strip
from system.grasping.trial import run_trial
from system.robot.errors import RobotError
from system.robot.kinematics import TOOL0_TO_TCP, inverse_kinematics

# 90 x 30 x 40 mm: the stroke (85 mm) closes only across the 30 mm side
BOX_SIZE_M = (0.09, 0.03, 0.04)
BOX_XY_M = (0.05, 0.02)
BOX_YAW_RAD = math.radians(30.0)
CENTROID_XY_TOL_M = 0.01  # the mask centroid's point lies over the box's centre ...
CENTROID_Z_TOL_M = 0.005  # ... and on its top face (the surface the camera sees)


class Turned:
    """A predictor whose rectangles are those of another turned by 90 deg."""

    name = "ground-truth rectangle turned 90 deg"

    def __init__(self, predictor) -> None:
        self.predictor = predictor

    def __call__(self, frame, truth):
        out = []
        for c in self.predictor(frame, truth):
            g = None if c.grasp is None else c.grasp + np.array([0, 0, 0, 0, math.pi / 2])
            out.append(GraspCandidate(c.class_name, c.box, g, c.score))
        return out


@pytest.fixture
def box_scene():
    scene = GraspScene()
    scene.target = scene.add_box(BOX_SIZE_M, BOX_XY_M, BOX_YAW_RAD)
    scene.start_robot(np.random.default_rng(1))
    yield scene
    scene.close()


def test_ground_truth_rectangle_grasps_the_box(box_scene, tmp_path):
    settings = TrialSettings()
    result = run_trial(box_scene, SimulatorTruth(), GroundTruthRectangles(), settings,
                       record_views=True)
    assert result.success, result.detail
    assert result.reason is None and result.stage == "hold"
    assert result.rise_m >= settings.success_rise_m
    assert result.prediction_correct
    cfg = result.configuration
    # the plates close across the 30 mm side: perpendicular to the box's long axis
    long_axis_base = Workcell().world_to_base(
        np.array([math.cos(BOX_YAW_RAD), math.sin(BOX_YAW_RAD), 0.0])) \
        - Workcell().world_to_base(np.zeros(3))
    assert abs(float(cfg.closing_dir @ long_axis_base)) < math.cos(math.radians(60))
    assert 0.03 < cfg.opening_m <= 0.085
    assert [name for name, _ in result.frames] == ["selection view", "look-down view",
                                                  "after the lift"]
    assert all(m.peak_speed_fraction <= 1.001 for m in result.motions)
    assert result.timings_s["total"] > 0 and result.simulated_s > settings.hold_s
    strip = write_frame_strip(result, tmp_path / "strip.png")
    assert len(result.frames) + len(result.views) == 9  # 3 camera frames, 6 observer views
    with Image.open(strip) as im:  # 4 panels a row, 3.2 x 2.7 in each (+ 0.4 in title), 90 dpi
        assert im.format == "PNG" and im.size == (4 * 288, 3 * 243 + 36)


def test_a_light_thin_slab_is_held():
    """A domino-like slab (76 x 38 x 9.5 mm, 25 g) is held, not squeezed through the table
    (the scene's solver iterations)."""
    scene = GraspScene()
    scene.target = scene.add_box((0.076, 0.038, 0.0095), BOX_XY_M, 0.5, mass_kg=0.025)
    scene.start_robot(np.random.default_rng(1))
    try:
        result = run_trial(scene, SimulatorTruth(), GroundTruthRectangles())
    finally:
        scene.close()
    assert result.success, result.detail


def test_rectangle_turned_90_degrees_fails(box_scene):
    result = run_trial(box_scene, SimulatorTruth(), Turned(GroundTruthRectangles()))
    assert not result.success
    assert result.reason in ("slip", "collision on approach")
    assert result.prediction_correct is False  # 90 deg off fails the 30 deg condition
    assert box_scene.position_m(box_scene.target)[2] < BOX_SIZE_M[2]  # still on the table


def test_out_of_reach_target_is_an_ik_failure_without_motion():
    scene = GraspScene()
    scene.target = scene.add_box((0.05, 0.03, 0.04), (0.0, 0.45))  # 0.75 m from axis 1
    scene.start_robot()
    try:
        result = run_trial(scene, SimulatorTruth(), GroundTruthRectangles())
    finally:
        scene.close()
    assert not result.success and result.reason == "IK failure"
    assert "out of reach" in result.detail
    assert [m.name for m in result.motions] == ["pan and tilt"]  # stage 1 never started
    np.testing.assert_allclose(result.q_end_rad, result.motions[-1].q_end_rad, atol=1e-6)


def test_simulator_truth_perception_finds_the_box(box_scene):
    robot, target = box_scene.robot, box_scene.target
    robot.move_joints(aim_camera(box_scene.workcell.world_to_base(
        box_scene.position_m(target))))
    frame = robot.camera_frame()
    found = SimulatorTruth()(frame, box_scene)
    chosen = select_target(found, frame.segmentation == target)
    assert chosen is not None and chosen.class_name == "box"
    centroid = centroid_point(chosen.mask, frame, robot.camera_pose())
    true_top = box_scene.position_m(target) + np.array([0.0, 0.0, BOX_SIZE_M[2] / 2])
    seen = box_scene.workcell.base_to_world(centroid.point_m)
    assert np.linalg.norm(seen[:2] - true_top[:2]) < CENTROID_XY_TOL_M
    assert abs(seen[2] - true_top[2]) < CENTROID_Z_TOL_M
    assert SIMULATOR_TRUTH == SimulatorTruth.name == "simulator-truth"


def test_work_cell_reaches_the_whole_drop_area():
    """The look-down pose and top-down grasps at the table (both closing directions) are
    reachable over a grid of the generator's drop area."""
    wc, s = Workcell(), TrialSettings()
    hx, hy = wc.workspace_half_m
    for x in np.linspace(-hx, hx, 5):
        for y in np.linspace(-hy, hy, 5):
            c = wc.world_to_base(np.array([x, y, 0.02]))
            try:
                q = inverse_kinematics(look_down_pose(c, s.delta_z_m, s.look_down_tilt_rad),
                                       aim_camera(c), TOOL0_TO_TCP)
                q_pre, _ = grasp_ik(c + [0, 0, s.pregrasp_m], np.array([1.0, 0, 0]), q)
                for closing in ((1.0, 0, 0), (0, 1.0, 0)):
                    grasp_ik(np.array([c[0], c[1], wc.table_z_m + 0.03]), np.array(closing),
                             q_pre)
            except RobotError as err:
                pytest.fail(f"({x:.2f}, {y:.2f}) m: {err}")


def test_missing_checkpoints_raise_errors_naming_the_path(tmp_path):
    missing = tmp_path / "nowhere" / "oognet.torchscript.pt"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        OOGNetPredictor(missing)
    det, grasp = tmp_path / "detector.pt", tmp_path / "grconvnet_rgbd.pt"
    with pytest.raises(FileNotFoundError, match=f"Faster R-CNN checkpoint {det}"):
        FasterRCNNGRConvNet(det, grasp)
    det.write_bytes(b"")
    with pytest.raises(FileNotFoundError, match=f"GR-ConvNet checkpoint {grasp}"):
        FasterRCNNGRConvNet(det, grasp)
    with pytest.raises(FileNotFoundError, match="maskrcnn.pt"):
        DetectorPerception.from_path(tmp_path / "maskrcnn.pt")

