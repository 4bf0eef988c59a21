"""One grasp trial in simulation (thesis 4.3.3, Fig. 4.4; 4.7.3 "Physical Evaluation").

1. **Select.** The camera is panned (axis 1) and tilted (axis 5) to bring the target into
   view (:func:`~system.grasping.poses.aim_camera`, standing in for the subject's MI
   control), a frame is taken and the perception reports masks and classes; the subject's
   P300 choice is simulated as the reported object covering the target best
   (:func:`~system.grasping.perception.select_target`). Its class is recorded and its
   centroid (eq. 4.3) with the depth there gives its 3-D point in the base frame (eq. 4.4).
2. **Stage 1.** The arm moves to ``delta_z`` above that point with the camera tilted to look
   down (:func:`~system.grasping.poses.look_down_pose`, IK of 4.3.3) and takes a new frame.
3. **Stage 2.** The grasp predictor runs on it; the target is re-identified by class: of the
   candidates of the recorded class, the one whose box centre is nearest the stage-1 point
   projected into the new image (4.3.3: objects of a class look alike, so the class and the
   place are all there is to go on). Its rectangle becomes a gripper configuration
   (:mod:`~system.grasping.gripper`); the gripper opens, moves to ``pregrasp_m`` above the
   grasp point, goes straight down along the table's normal in ``approach_step_m`` steps,
   closes and lifts by ``lift_m``, then holds for ``hold_s``.

Success: the target is ``success_rise_m`` above its rest height after the lift and still
after the hold. A failure has one reason of :data:`FAILURE_REASONS`:

* ``"no detection"``: the perception reports no object covering the target, its mask has no
  valid depth, or the predictor finds no object of the recorded class in the new view;
* ``"wrong object"``: the re-identified candidate's rectangle centre lies on another object
  (by the segmentation buffer, used for scoring only), or another object was lifted instead;
* ``"no grasp"``: the candidate has no rectangle, it is wider than the stroke, or there is no
  depth at its centre;
* ``"IK failure"``: a pose is refused by the robot (:class:`~system.robot.errors.RobotError`);
  the refused motion does not start, so the arm stays where it was;
* ``"collision on approach"``: on the way down the gripper touches the table, or anything with
  its body or the ends of its fingers (a contact whose normal is more than 45 deg from the
  closing direction), or pushes the target more than ``PUSH_TOL_M``;
* ``"slip"``: the target did not rise with the gripper or fell during the hold.

:func:`run_trial` returns a :class:`TrialResult` and raises for none of these.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from oognet.metrics.rectangle import is_grasp_correct
from oognet.sim.camera import RGBDFrame
from system.grasping.gripper import GripperConfiguration, NoGrasp, gripper_configuration
from system.grasping.perception import Perception, centroid_point, select_target
from system.grasping.poses import aim_camera, grasp_ik, look_down_ik
from system.grasping.predictors import FrameTruth, GraspCandidate, GraspPredictor
from system.grasping.scene import GraspScene
from system.grasping.settings import TrialSettings
from system.robot.camera import INTRINSICS
from system.robot.errors import RobotError
from system.robot.interface import Motion
from system.robot.irb120_spec import max_speeds_rad_s

FAILURE_REASONS = ("no detection", "wrong object", "no grasp", "IK failure",
                   "collision on approach", "slip")
PUSH_TOL_M = 0.02  # the target pushed further than this on the approach is a collision
END_CONTACT_COS = math.cos(math.radians(45.0))
CONTACT_GAP_M = 0.0005  # pybullet also lists pairs a little apart: only these touch


class TrialFailure(Exception):
    """An expected failure of a trial, with its reason (one of :data:`FAILURE_REASONS`)."""

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in FAILURE_REASONS:
            raise ValueError(f"reason must be one of {FAILURE_REASONS}, got {reason!r}")
        super().__init__(f"{reason}: {detail}")
        self.reason, self.detail = reason, detail


@dataclass(frozen=True)
class MotionSummary:
    """One motion of the trial: its name, simulated duration (s), the largest measured axis
    speed as a fraction of its maximum, the configuration (6,) it ended in (rad), and the
    measured trace: times (n,) s from the motion's start and axis angles (n, 6) rad."""

    name: str
    duration_s: float
    peak_speed_fraction: float
    q_end_rad: np.ndarray
    t_s: np.ndarray | None = None
    q_rad: np.ndarray | None = None


@dataclass
class TrialResult:
    """What a trial did and how it ended.

    ``success`` and ``reason`` (``None`` on success, else one of :data:`FAILURE_REASONS`,
    with ``detail`` the message); ``stage`` where it ended; ``recorded_class`` the class
    chosen in selection; ``grasp`` the rectangle used (px) and ``prediction_correct`` whether
    it passes the rectangle metric (4.7.3) against the target's annotated rectangles in the
    same frame (``None`` if no rectangle was predicted); ``configuration`` the gripper's;
    ``rise_m`` the target's height above its rest height at the end; ``frames`` the
    camera frames taken, by name; ``views`` (if asked for) RGB images from a fixed
    observer's camera, by name; ``motions`` every joint motion; ``q_start_rad`` and
    ``q_end_rad``; ``timings_s`` wall-clock seconds per part and ``simulated_s``.
    """

    success: bool = False
    reason: str | None = None
    detail: str = ""
    stage: str = "select"
    layout: str = "custom"
    target_class: str = ""
    recorded_class: str | None = None
    grasp: np.ndarray | None = None
    prediction_correct: bool | None = None
    configuration: GripperConfiguration | None = None
    rise_m: float = 0.0
    frames: list[tuple[str, RGBDFrame]] = field(default_factory=list)
    views: list[tuple[str, np.ndarray]] = field(default_factory=list)
    motions: list[MotionSummary] = field(default_factory=list)
    q_start_rad: np.ndarray | None = None
    q_end_rad: np.ndarray | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    simulated_s: float = 0.0


def reidentify(candidates: list[GraspCandidate], class_name: str,
               expected_px: np.ndarray) -> GraspCandidate | None:
    """4.3.3's re-identification: of the candidates of ``class_name``, the one whose box
    centre is nearest ``expected_px`` (the stage-1 point projected into the new view)."""
    same = [c for c in candidates if c.class_name == class_name]
    if not same:
        return None
    centres = np.array([[(c.box[0] + c.box[2]) / 2, (c.box[1] + c.box[3]) / 2] for c in same])
    return same[int(np.argmin(np.linalg.norm(centres - expected_px, axis=1)))]


def project(point_m: np.ndarray, camera_in_base: np.ndarray) -> np.ndarray:
    """A base-frame point's pixel (continuous coordinates) in the camera's image."""
    p = camera_in_base[:3, :3].T @ (np.asarray(point_m) - camera_in_base[:3, 3])
    return np.array([p[0] / p[2] * INTRINSICS.fx + INTRINSICS.cx + 0.5,
                     p[1] / p[2] * INTRINSICS.fy + INTRINSICS.cy + 0.5])


class _Trial:
    """The state of one running trial (see :func:`run_trial`)."""

    def __init__(self, scene: GraspScene, settings: TrialSettings, record_views: bool,
                 rng: np.random.Generator) -> None:
        if scene.robot is None or scene.target is None:
            raise ValueError("the scene needs a robot (start_robot) and a target")
        self.scene, self.robot, self.settings = scene, scene.robot, settings
        self.record_views, self.rng = record_views, rng
        self.result = TrialResult(layout=scene.layout,
                                  target_class=scene.objects[scene.target].class_name)
        self.result.q_start_rad = self.robot.joint_state().q_rad
        self.rest_heights = {b: float(scene.position_m(b)[2]) for b in scene.objects}
        self.aimed: int | None = None  # the object under the rectangle's centre

    # --- helpers ---------------------------------------------------------------------------
    def move(self, name: str, q: np.ndarray, speed_fraction: float) -> Motion:
        motion = self.robot.move_joints(q, speed_fraction=speed_fraction)
        m = motion.measured
        self.result.motions.append(MotionSummary(
            name, float(m.t_s[-1]),
            float(np.max(np.abs(m.qdot_rad_s) / max_speeds_rad_s())), m.q_rad[-1].copy(),
            m.t_s.copy(), m.q_rad.copy()))
        self.result.simulated_s += float(m.t_s[-1])
        return motion

    def frame(self, name: str) -> RGBDFrame:
        f = self.robot.camera_frame()
        self.result.frames.append((name, f))
        return f

    def view(self, name: str) -> None:
        if self.record_views:
            self.result.views.append((name, observer_view(self.scene)))

    def rise_m(self, body: int) -> float:
        return float(self.scene.position_m(body)[2]) - self.rest_heights[body]

    def stage(self, name: str) -> None:
        self.result.stage = name

    # --- the trial ---------------------------------------------------------------------------
    def run(self, perception: Perception, predictor: GraspPredictor) -> None:
        self.grasp(*self.select(perception), predictor)

    def select(self, perception: Perception) -> tuple[str, np.ndarray]:
        """Pan and tilt to the target, perceive, choose (4.3.2); returns the chosen object's
        class and its centroid's 3-D point (m, base frame)."""
        scene, robot, s, r = self.scene, self.robot, self.settings, self.result
        target = scene.target
        clock = time.perf_counter()
        target_base = scene.workcell.world_to_base(scene.position_m(target))
        self.move("pan and tilt", aim_camera(target_base), s.speed_fraction)
        first = self.frame("selection view")
        self.view("selection")
        found = perception(first, scene)
        chosen = select_target(found, first.segmentation == target)
        if chosen is None:
            raise TrialFailure("no detection", f"{perception.name} reports no object covering "
                                               f"the target in the selection view")
        r.recorded_class = chosen.class_name
        centroid = centroid_point(chosen.mask, first, robot.camera_pose())
        if centroid is None:
            raise TrialFailure("no detection", "the target's mask has no valid depth")
        r.timings_s["select"] = time.perf_counter() - clock
        return chosen.class_name, centroid.point_m

    def grasp(self, class_name: str, point_m: np.ndarray, predictor: GraspPredictor) -> None:
        """Stages 1 and 2 of 4.3.3 for the chosen object of class ``class_name`` whose
        centroid is at ``point_m`` (base frame), then the grasp's execution."""
        scene, robot, s, r = self.scene, self.robot, self.settings, self.result
        target = scene.target
        r.recorded_class = class_name
        # stage 1: delta_z above the centroid, camera looking down (4.3.3)
        clock = time.perf_counter()
        self.stage("stage 1")
        q_look = look_down_ik(point_m, s.delta_z_m, s.look_down_tilt_rad,
                              robot.joint_state().q_rad)
        self.move("to delta_z above the target", q_look, s.speed_fraction)
        view = self.frame("look-down view")
        self.view("look-down")
        r.timings_s["stage 1"] = time.perf_counter() - clock
        # stage 2: predict, re-identify, configure (4.3.3)
        clock = time.perf_counter()
        self.stage("stage 2")
        truth = self.truth(view)
        candidates = predictor(view, truth)
        camera = robot.camera_pose()
        candidate = reidentify(candidates, class_name, project(point_m, camera))
        r.timings_s["predict"] = time.perf_counter() - clock
        if candidate is None:
            raise TrialFailure("no detection", f"{predictor.name} finds no "
                                               f"{class_name!r} in the look-down view")
        if candidate.grasp is None:
            raise TrialFailure("no grasp", f"{predictor.name} gives the target no rectangle")
        r.grasp = np.asarray(candidate.grasp, dtype=float)
        annotated = truth.rectangles.get(target, np.zeros((0, 5)))
        r.prediction_correct = bool(len(annotated)) and is_grasp_correct(r.grasp, annotated)
        self.aimed = self.aimed_body(view, r.grasp)
        try:
            cfg = gripper_configuration(r.grasp, view, camera, scene.workcell.table_z_m, s)
        except NoGrasp as err:
            raise TrialFailure("no grasp", str(err)) from err
        r.configuration = cfg
        clock = time.perf_counter()
        self.stage("approach")
        self.execute(cfg)
        r.timings_s["execute"] = time.perf_counter() - clock

    def truth(self, frame: RGBDFrame) -> FrameTruth:
        masks = {b: m for b, m in self.scene.masks(frame).items() if m.any()}
        return FrameTruth(classes={b: self.scene.objects[b].class_name for b in masks},
                          masks=masks, rectangles=self.scene.annotate(frame, self.rng))

    def aimed_body(self, frame: RGBDFrame, rectangle: np.ndarray) -> int | None:
        """The object under the rectangle's centre (scoring only); ``None`` for the table."""
        h, w = frame.segmentation.shape
        col = min(max(int(math.floor(rectangle[0])), 0), w - 1)
        row = min(max(int(math.floor(rectangle[1])), 0), h - 1)
        body = int(frame.segmentation[row, col])
        return body if body in self.scene.objects else None

    def execute(self, cfg: GripperConfiguration) -> None:
        s, robot, r, target = self.settings, self.robot, self.result, self.scene.target
        up = np.array([0.0, 0.0, 1.0])
        # every pose of the approach is solved before the gripper moves
        q_pre, closing = grasp_ik(cfg.tcp_m + s.pregrasp_m * up, cfg.closing_dir,
                                  robot.joint_state().q_rad)
        n = max(1, math.ceil(s.pregrasp_m / s.approach_step_m))
        path, q = [], q_pre
        for k in range(1, n + 1):
            q, _ = grasp_ik(cfg.tcp_m + s.pregrasp_m * (1 - k / n) * up, closing, q)
            path.append(q)
        robot.open_gripper(cfg.opening_m)
        self.move("to the pre-grasp pose", q_pre, s.speed_fraction)
        self.view("pre-grasp")
        start_xy = self.scene.position_m(target)[:2]
        for k, q in enumerate(path):
            self.move(f"approach step {k + 1}", q, s.approach_speed_fraction)
            hit = self.approach_contact(closing)
            pushed = float(np.linalg.norm(self.scene.position_m(target)[:2] - start_xy))
            if hit or pushed > PUSH_TOL_M:
                self.view("collision")
                raise TrialFailure("collision on approach",
                                   hit or f"the target was pushed {pushed * 1000:.0f} mm")
        self.stage("grasp")
        robot.close_gripper()
        self.view("closed")
        q_lift, q_cur = [], robot.joint_state().q_rad
        n_lift = max(1, math.ceil(s.lift_m / s.approach_step_m))
        for k in range(1, n_lift + 1):
            q_cur, _ = grasp_ik(cfg.tcp_m + s.lift_m * k / n_lift * up, closing, q_cur)
            q_lift.append(q_cur)
        self.stage("lift")
        for k, q in enumerate(q_lift):
            self.move(f"lift step {k + 1}", q, s.approach_speed_fraction)
        lifted = self.rise_m(target)
        self.frame("after the lift")
        self.view("lifted")
        self.stage("hold")
        hold = robot.move_joints(robot.joint_state().q_rad, duration_s=s.hold_s)
        self.result.simulated_s += float(hold.measured.t_s[-1])
        r.rise_m = held = self.rise_m(target)
        self.view("held")
        if lifted >= s.success_rise_m and held >= s.success_rise_m:
            r.success = True
            return
        others = [b for b in self.scene.objects if b != target
                  and self.rise_m(b) >= s.success_rise_m]
        if others or (self.aimed is not None and self.aimed != target):
            raise TrialFailure("wrong object", "the gripper took another object" if others
                               else "the rectangle's centre lies on another object")
        raise TrialFailure("slip", f"the target rose {lifted * 1000:.0f} mm with the lift and "
                                   f"is {held * 1000:.0f} mm up after the hold (needs "
                                   f"{s.success_rise_m * 1000:.0f} mm)")

    def approach_contact(self, closing_dir: np.ndarray) -> str:
        """A contact that makes the approach a collision (see the module docstring), as a
        message, or ``""``."""
        robot, client = self.robot, self.scene.client
        fingers = set(robot.finger_joints)
        closing_world = robot.world_to_base[:3, :3] @ closing_dir
        for c in pb.getContactPoints(bodyA=robot.body, physicsClientId=client):
            other, link, gap_m = c[2], c[3], c[8]
            if link < 0 or gap_m > CONTACT_GAP_M:  # the base on its pedestal; not touching
                continue
            if other == self.scene.table.table_id or other == getattr(self.scene, "pedestal",
                                                                     None):
                return "the gripper touched the table"
            if other not in self.scene.objects:
                continue
            name = self.scene.objects[other].class_name
            if link not in fingers:
                part = pb.getJointInfo(robot.body, link, physicsClientId=client)[12].decode()
                return f"the robot's {part} touched the {name}"
            if abs(float(np.dot(c[7], closing_world))) < END_CONTACT_COS:
                return f"a finger landed on the {name}"
        return ""


def run_trial(scene: GraspScene, perception: Perception, predictor: GraspPredictor,
              settings: TrialSettings | None = None, record_views: bool = False,
              rng: np.random.Generator | None = None) -> TrialResult:
    """Run one trial on ``scene`` (robot started, target set) and return its result; the
    expected failures of :data:`FAILURE_REASONS` end the trial with a reason, never raise.

    Parameters
    ----------
    scene : GraspScene
        The table, the objects, the target and the robot.
    perception : Perception
        Masks and classes for the selection (a detector or :class:`SimulatorTruth`).
    predictor : GraspPredictor
        Stage 2's grasp rectangles.
    settings : TrialSettings, optional
        The trial's named parameters (default :class:`TrialSettings`).
    record_views : bool
        Also render a fixed observer's view at each step (for :func:`write_frame_strip`).
    rng : numpy Generator, optional
        Draws of the annotator (default seed 0).

    Returns
    -------
    TrialResult
    """
    return _run(scene, settings, record_views, rng, lambda t: t.run(perception, predictor))


def run_grasp(scene: GraspScene, class_name: str, point_m: np.ndarray,
              predictor: GraspPredictor, settings: TrialSettings | None = None,
              record_views: bool = False, rng: np.random.Generator | None = None
              ) -> TrialResult:
    """Grasp the object a user chose, from where the arm stands: stages 1 and 2 of 4.3.3
    and the execution, as in :func:`run_trial` without its selection step.

    Parameters
    ----------
    scene : GraspScene
        The table, the objects, the target (the object the user wants, for scoring) and the
        robot.
    class_name : str
        The chosen object's class as the detector reported it (re-identification, 4.3.3).
    point_m : array (3,)
        Its centroid's 3-D point in the base frame (eqs. 4.3-4.4), in metres.
    predictor : GraspPredictor
        Stage 2's grasp rectangles.
    settings, record_views, rng
        As for :func:`run_trial`.

    Returns
    -------
    TrialResult
        ``stage`` starts at ``"stage 1"``; the failures are those of :func:`run_trial`.
    """
    point = np.asarray(point_m, dtype=float)
    return _run(scene, settings, record_views, rng,
                lambda t: t.grasp(class_name, point, predictor))


def run_execution(scene: GraspScene, configuration: GripperConfiguration,
                  settings: TrialSettings | None = None, record_views: bool = False,
                  rng: np.random.Generator | None = None) -> TrialResult:
    """Execute a gripper configuration from where the arm stands: open, pre-grasp pose,
    straight approach, close, lift and hold (4.3.3), scored as :func:`run_trial` scores it.

    Parameters
    ----------
    scene : GraspScene
        The table, the objects, the target and the robot.
    configuration : GripperConfiguration
        Where and how to grasp (:func:`~system.grasping.gripper.gripper_configuration`).
    settings, record_views, rng
        As for :func:`run_trial`.

    Returns
    -------
    TrialResult
    """
    def body(trial: _Trial) -> None:
        trial.result.configuration = configuration
        trial.stage("approach")
        trial.execute(configuration)

    return _run(scene, settings, record_views, rng, body)


def _run(scene: GraspScene, settings: TrialSettings | None, record_views: bool,
         rng: np.random.Generator | None, body: Callable[[_Trial], None]) -> TrialResult:
    """Run ``body`` on a new trial state, turning the expected failures into its reason."""
    trial = _Trial(scene, settings or TrialSettings(), record_views,
                   rng if rng is not None else np.random.default_rng(0))
    start = time.perf_counter()
    try:
        body(trial)
    except TrialFailure as failure:
        trial.result.reason, trial.result.detail = failure.reason, failure.detail
    except RobotError as err:
        trial.result.reason, trial.result.detail = "IK failure", str(err)
    trial.result.q_end_rad = trial.robot.joint_state().q_rad
    trial.result.timings_s["total"] = time.perf_counter() - start
    return trial.result


def observer_view(scene: GraspScene, size_px: tuple[int, int] = (320, 240)) -> np.ndarray:
    """An RGB image ``(H, W, 3)`` of the work cell from a fixed camera beside it (for the
    frame strips; the controller never sees it)."""
    w, h = size_px
    view = pb.computeViewMatrix([1.0, 0.55, 0.75], [0.0, -0.15, 0.15], [0, 0, 1])
    proj = pb.computeProjectionMatrixFOV(55.0, w / h, 0.05, 5.0)
    _, _, rgba, _, _ = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER,
                                         physicsClientId=scene.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[..., :3].copy()
