"""The two baselines of Tables 4.6 and 4.7 on the simulated IRB 120: hybrid closed-loop BCIs
with manual trajectory planning (thesis 4.7.4), MI+ErrP [34] and SSVEP+MI+P300 [33].

Both are the link-by-link schemes of :mod:`system.control.simulation`, here driving the same
arm and scene as the proposed system: ``"mi_errp"`` is MI start, ErrP stop and a fixed offset
turn back ([19] in 4.7.4's text; ``make_controller("mi_errp")``, Table 3.5's MI+ErrP row,
whose SSE and overshoot Table 4.6 repeats, and Table 2.16's 31 s settling time), not chapter
3's fuzzy scheme; ``"ssvep_mi_p300"`` is chapter 2's scheme ([207]; Algorithm 1,
``"proposed"`` there). One trial (:func:`run_baseline_trial`):

1. **Goal.** The manual schemes have no grasp network: the user is given the best grasp, so
   only the positioning decides. As :func:`~system.grasping.trial.run_trial` does with
   simulator-truth perception, the camera is aimed at the target, the centroid of its true
   mask gives its 3-D point (eqs. 4.3-4.4), the arm looks down at it from
   ``settings.delta_z_m`` (:func:`~system.grasping.poses.look_down_ik`), the
   target's annotated rectangle nearest its mask centroid
   (:func:`~system.grasping.predictors.best_rectangle`, what
   :class:`~system.grasping.predictors.GroundTruthRectangles` gives) becomes a gripper
   configuration (:func:`~system.grasping.gripper.gripper_configuration`), and the goal is
   the configuration of the pre-grasp pose ``settings.pregrasp_m`` above its TCP
   (:func:`~system.grasping.poses.grasp_ik`, nearest the start). The arm then goes back to
   its start posture. This planning takes no trial time and is not logged as motion.
2. **Positioning.** Axes 1-3 are chapter 2's three links (2.5.3): in a random order, as
   ``simulate_trial`` does, SSVEP selects each (``select_link``; the code selects links by
   SSVEP for every scheme of Tables 2.15 and 3.5, MI+ErrP included, although [19] itself
   used a fixed order), MI decides its direction (``decide_direction``) and the scheme's
   controller drives the link from its start angle towards ``q_goal[j] - q_start[j]``
   (``simulate_link``). Axes 4-6 are set to the goal's values by the first motion of the
   trial, during the first link's selection (the manual schemes move three links; the wrist
   orientation is given like the grasp). A link whose displacement is under
   :data:`MIN_DISPLACEMENT_RAD` needs no motion and is skipped (it counts as reached).
3. **The arm follows each trace.** The simulated link angle is sent to the arm every
   ``sample_s`` (:data:`SAMPLE_S`) of simulated time with ``move_joints(q, duration_s=...)``;
   a sample the quintic profile cannot reach within the axis speeds and accelerations in that
   time is merged with the next (the arm runs the chord), and the last sample of a trace gets
   at least its shortest duration. A command outside the axis ranges (a link driven past
   its limit, e.g. an ErrP never detected) is refused by the robot and ends the trial with
   reason ``"IK failure"``; nothing beyond the limits is ever sent.
4. **Grasp.** From where the links ended, :func:`~system.grasping.trial.run_execution` runs
   the grasp with the goal's orientation and opening at the *reached* position: the TCP
   position given by the forward kinematics of the measured joint angles is the pre-grasp
   point, and the gripper descends ``settings.pregrasp_m`` straight down from there (a
   height error the user left stays in the descent).

Times are simulated seconds on the trial's clock. The positioning time is the links'
simulated time (selection, reaction, MI decision, motion and ``TaskConfig.hold_s`` each);
the grasping time is :attr:`~system.grasping.trial.TrialResult.simulated_s`. Metrics
(section 2.7, 4.7.4): ``sse_pct`` and ``overshoot_pct`` are means over the moved links'
``Episode.metrics()`` (percent of each link's displacement); ``settling_s`` is when the end
effector settled, i.e. the last link's settling time counted from the trial start (each
link's settling plus its start offset on the trial clock; a link never moves after its turn,
so the arm is settled once every link is), ``None`` if any link never settled or the
positioning ended early.

The record (:class:`~system.online.records.TrialRecord`): ``"positioning"`` succeeds when
every moved link ends in its 2% band (2% of its displacement, ``tolerance_span_rad`` None as
in Tables 2.15 and 3.5), one attempt (the online protocol of Table 4.7); ``"grasping"``
exists when the grasp ran. ``bci_correct``: no wrong link selection, no wrong MI direction,
every link in its band and nothing refused; ``online_success``: that and the grasp;
``success``: the target lifted and held; ``reason``: ``None`` on success, else the grasp's
failure or, if the grasp never ran, the positioning's (``"IK failure"``, ``"link k not
selected in 60 s"``, ``"no grasp"`` when the target has no annotated rectangle to plan with).

Decoded decisions (``decoded`` events, ``stage="positioning"``, ``label`` what was decoded,
``intent`` what the user meant): every SSVEP selection (``select_link`` returns only the
count of wrong selections and the total time, so the wrong ones are logged at the selection's
end with label ``"other link"``), the first MI direction of each link, and every decoded stop
(P300 or ErrP; intended when the link was moving away from the target, else a false alarm).
The MI+ErrP controller's own MI re-decisions after a stop short of the target are counted in
``bci_correct`` through ``Episode.wrong_directions`` but are not logged: the controller does
not expose them.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from system.control.decoders import DecoderModel
from system.control.reporting import decay_ratios
from system.control.simulation import (
    Decoders,
    Episode,
    LinkDynamics,
    SchemeParams,
    TaskConfig,
    decide_direction,
    make_controller,
    select_link,
    simulate_link,
)
from system.grasping.gripper import GripperConfiguration, NoGrasp, gripper_configuration
from system.grasping.perception import centroid_point
from system.grasping.poses import aim_camera, grasp_ik, look_down_ik
from system.grasping.predictors import best_rectangle
from system.grasping.scene import GraspScene
from system.grasping.settings import TrialSettings
from system.grasping.trial import TrialResult, run_execution
from system.online.records import METHODS, EventLog, StageRecord, TrialRecord, mean_or_none
from system.robot.errors import RobotError
from system.robot.trajectory import quintic_duration_s

#: Method name (:data:`~system.online.records.METHODS`) -> scheme of ``make_controller``.
BASELINE_SCHEMES = {"mi_errp": "mi_errp", "ssvep_mi_p300": "proposed"}
#: The task on the arm: 10 ms steps as in Tables 2.14-3.5; 60 s per link (the thesis' links
#: settle in 16-31 s, Tables 3.5 and 4.6; a link not done by then has failed); 1 s held after
#: a scheme finished (G_in's slow pole, 2.3/s, has decayed 10-fold), counted as trial time.
ARM_TASK = TaskConfig(dt_s=0.01, max_time_s=60.0, hold_s=1.0)
SAMPLE_S = 0.2  # the simulated link angle is sent to the arm this often (s)
MIN_DISPLACEMENT_RAD = 1e-3  # a link this close to its goal is not moved (0.06 deg)
REACH_S = 6.0  # MI+ErrP: nominal time to reach the target at constant speed (Tables 2.15, 3.5)
_UP = np.array([0.0, 0.0, 1.0])


def scheme_params(method: str, decoders: Decoders) -> SchemeParams:
    """The parameters Tables 2.15 and 3.5 run a baseline with: MI+ErrP at constant speed
    reaching the target in :data:`REACH_S`; SSVEP+MI+P300 at Table 2.14's cell n = 3,
    T = 2 s with the decay of the noise-free K/Ts optimum (Fig. 2.9, ``decay_ratios``)."""
    if BASELINE_SCHEMES[method] == "proposed":
        lam = decay_ratios("time", 3, 2.0, 2.5, "crossing", decoders.p300)[0]
        return SchemeParams(n=3, interval_s=2.0, decay_per_s=lam, reversal="crossing")
    return SchemeParams(interval_s=REACH_S)


def perfect(model: DecoderModel) -> DecoderModel:
    """``model`` that always detects, never false-alarms and takes exactly its mean delay."""
    return replace(model, tpr=1.0, fpr=0.0, latency_sd_s=0.0, confusion=None)


def goal_configuration(scene: GraspScene, settings: TrialSettings,
                       rng: np.random.Generator) -> tuple[np.ndarray, GripperConfiguration]:
    """Step 1 of the module docstring: (pre-grasp configuration (6,) rad, gripper
    configuration) for the scene's target, the arm back at its start posture afterwards.
    Raises :class:`RobotError` (unreachable) or :class:`NoGrasp` (no rectangle)."""
    robot, target = scene.robot, scene.target
    q0 = robot.joint_state().q_rad
    try:
        robot.move_joints(aim_camera(scene.workcell.world_to_base(scene.position_m(target))),
                          speed_fraction=1.0)
        first = robot.camera_frame()
        centroid = centroid_point(first.segmentation == target, first, robot.camera_pose())
        if centroid is None:
            raise NoGrasp("the target shows no valid depth from the start position")
        robot.move_joints(look_down_ik(centroid.point_m, settings.delta_z_m,
                                       settings.look_down_tilt_rad, q0), speed_fraction=1.0)
        frame = robot.camera_frame()
        camera = robot.camera_pose()
    finally:
        robot.move_joints(q0, speed_fraction=1.0)
    mask = frame.segmentation == target
    if not mask.any():
        raise NoGrasp("the target is not visible in the look-down view")
    rectangles = scene.annotate(frame, rng).get(target, np.zeros((0, 5)))
    rectangle = best_rectangle(rectangles, mask)
    if rectangle is None:
        raise NoGrasp("the target has no annotated rectangle in the look-down view")
    cfg = gripper_configuration(rectangle, frame, camera, scene.workcell.table_z_m, settings)
    q_goal, closing = grasp_ik(cfg.tcp_m + settings.pregrasp_m * _UP, cfg.closing_dir, q0)
    return q_goal, replace(cfg, closing_dir=closing)


class _Positioning:
    """The three links of one baseline trial on the arm (steps 2-3 of the module docstring)."""

    def __init__(self, scheme: str, params: SchemeParams, decoders: Decoders,
                 task: TaskConfig, scene: GraspScene, rng: np.random.Generator,
                 log: EventLog, sample_s: float) -> None:
        self.scheme, self.params, self.dec, self.task = scheme, params, decoders, task
        self.robot, self.rng, self.log, self.sample_s = scene.robot, rng, log, sample_s
        self.dynamics = LinkDynamics(task.dt_s)
        self.t = 0.0  # trial clock (s)
        self.episodes: list[tuple[float, Episode]] = []  # (start on the trial clock, episode)
        self.windows = self.windows_correct = 0
        self.reason: str | None = None
        self.pending: list[tuple[float, str, dict]] = []  # a link's events, logged in time order

    def flush(self) -> None:
        for t_s, kind, fields in sorted(self.pending, key=lambda e: e[0]):
            self.log.add(t_s, kind, **fields)
        self.pending.clear()

    def decoded(self, t_s: float, label: str, intent: str) -> None:
        self.windows += 1
        self.windows_correct += int(label == intent)
        self.pending.append((t_s, "decoded", {"stage": "positioning", "label": label,
                                              "intent": intent}))

    def move(self, t_s: float, name: str, q: np.ndarray, duration_s: float) -> None:
        motion = self.robot.move_joints(q, duration_s=duration_s)
        self.pending.append((t_s, "robot", {"name": name,
                                            "duration_s": float(motion.measured.t_s[-1]),
                                            "q": motion.measured.q_rad[-1]}))

    def run(self, q_start: np.ndarray, q_goal: np.ndarray) -> None:
        """Position axes 1-3 in a random order (axes 4-6 with the first motion); sets
        ``reason`` on a failure that ends the trial."""
        q_cmd = q_start.copy()
        wrist_pending = True
        try:
            for link in self.rng.permutation(3) + 1:
                j = int(link) - 1
                target = float(q_goal[j] - q_start[j])
                if abs(target) < MIN_DISPLACEMENT_RAD:
                    q_cmd[j] = q_goal[j]
                    continue
                episode, start_s = self.link(int(link), target)
                if episode is None:
                    return
                if wrist_pending:  # axes 4-6 during the first link's selection
                    q_cmd[3:] = q_goal[3:]
                    self.move(self.t, "wrist to the goal orientation", q_cmd,
                              max(start_s, quintic_duration_s(self.robot.joint_state().q_rad,
                                                              q_cmd)))
                    wrist_pending = False
                self.follow(episode, j, q_start[j], q_cmd, start_s)
                self.t += len(episode.t_s) * self.task.dt_s
                self.flush()
            if wrist_pending:  # no link needed to move
                q_cmd[3:] = q_goal[3:]
                self.move(self.t, "wrist to the goal orientation", q_cmd,
                          quintic_duration_s(self.robot.joint_state().q_rad, q_cmd))
        except RobotError as err:
            self.reason = "IK failure"
            self.pending.append((self.t, "message", {"text": f"the robot refused a command: "
                                                             f"{err}"}))
        finally:
            self.flush()

    def link(self, link: int, target: float) -> tuple[Episode | None, float]:
        """Select, decide and simulate one link; (its episode or ``None`` if SSVEP never
        selected it, its motion start on the episode's clock)."""
        task, dec, rng = self.task, self.dec, self.rng
        select_s, wrong = select_link(dec.ssvep, task, rng, link - 1)  # Table 2.2
        done_s = self.t + min(select_s, task.max_time_s)
        for _ in range(wrong):
            self.decoded(done_s, "other link", f"link {link}")
        if not math.isfinite(select_s) or select_s > task.max_time_s:
            self.t = done_s
            self.reason = f"link {link} not selected in {task.max_time_s:g} s"
            return None, 0.0
        self.decoded(done_s, f"link {link}", f"link {link}")
        mi_s, direction_ok = decide_direction(dec.mi, rng, target)  # Table 2.3
        start_s = select_s + task.reaction_s(rng) + mi_s
        towards = "counter-clockwise" if target > 0 else "clockwise"
        away = "clockwise" if target > 0 else "counter-clockwise"
        self.decoded(self.t + start_s, towards if direction_ok else away, towards)
        controller = make_controller(self.scheme, target, self.params, dec, task, rng,
                                     direction_ok)
        episode = simulate_link(controller, target, task, start_s, self.dynamics)
        episode.link, episode.wrong_selections = link, wrong
        self.episodes.append((self.t, episode))
        for e_s in episode.events_s:  # decoded stops: meant while moving away from the target
            i = max(int(round(e_s / task.dt_s)), 1)
            meant = episode.velocity_ref_rad_s[i - 1] * (target - episode.position_rad[i - 1]) < 0
            self.decoded(self.t + e_s, "stop", "stop" if meant else "continue")
        return episode, start_s

    def follow(self, episode: Episode, j: int, q_j0: float, q_cmd: np.ndarray,
               start_s: float) -> None:
        """Send axis ``j`` along the episode's trace from its motion start (see step 3)."""
        dt = self.task.dt_s
        n = len(episode.t_s)
        stride = max(1, int(round(self.sample_s / dt)))
        first = min(int(math.ceil(start_s / dt - 1e-9)), n - 1)
        indices = list(range(first + stride, n, stride))
        if not indices or indices[-1] != n - 1:
            indices.append(n - 1)
        prev = first
        for i in indices:
            q_next = q_cmd.copy()
            q_next[j] = q_j0 + episode.position_rad[i]
            if abs(q_next[j] - q_cmd[j]) < 1e-6:
                prev = i  # the link is at rest here: nothing to send
                continue
            duration = (i - prev) * dt
            shortest = quintic_duration_s(q_cmd, q_next)
            if shortest > duration and i != n - 1:
                continue  # too far for this interval: merged with the next sample
            try:
                self.move(self.t + prev * dt, f"link {episode.link}", q_next,
                          max(duration, shortest))
            except RobotError:  # refused: the arm stays at the last sample sent
                end = max(prev + 1, 2)
                episode.t_s, episode.position_rad = episode.t_s[:end], episode.position_rad[:end]
                episode.velocity_ref_rad_s = episode.velocity_ref_rad_s[:end]
                episode.events_s = [e for e in episode.events_s if e < episode.t_s[-1]]
                self.t += prev * dt
                raise
            q_cmd[:] = q_next
            prev = i


def run_baseline_trial(method: str, scene: GraspScene, subject: int, trial: int,
                       rng: np.random.Generator, log: EventLog,
                       decoders: Decoders | None = None,
                       settings: TrialSettings | None = None, *,
                       params: SchemeParams | None = None, task: TaskConfig | None = None,
                       sample_s: float = SAMPLE_S) -> TrialRecord:
    """One trial of a manual-planning baseline of Tables 4.6-4.7 (see the module docstring).

    Parameters
    ----------
    method : str
        A key of :data:`BASELINE_SCHEMES` (``"mi_errp"`` or ``"ssvep_mi_p300"``).
    scene : GraspScene
        Objects, target and robot (started, at its start posture).
    subject, trial : int
        Written into the record.
    rng : numpy Generator
        The user's decisions, the link order and the annotator's draws.
    log : EventLog
        Appended to: ``trial_start`` first, ``trial_end`` (the record) last.
    decoders : Decoders, optional
        The decoder models (default Tables 2.5, 2.6, 3.1).
    settings : TrialSettings, optional
        The grasp's parameters (default :class:`TrialSettings`).
    params : SchemeParams, optional
        The scheme's parameters (default :func:`scheme_params`).
    task : TaskConfig, optional
        The link simulation's settings (default :data:`ARM_TASK`).
    sample_s : float
        How often (simulated s) the link angle is sent to the arm.

    Returns
    -------
    TrialRecord
        With the stages ``"positioning"`` and, if the arm was not refused, ``"grasping"``.

    Raises
    ------
    ValueError
        ``method`` is not a baseline, or ``sample_s`` is not positive.
    """
    if method not in BASELINE_SCHEMES:
        raise ValueError(f"method must be one of {sorted(BASELINE_SCHEMES)} (the baselines of "
                         f"{METHODS}), got {method!r}")
    if sample_s <= 0:
        raise ValueError(f"sample_s must be > 0, got {sample_s}")
    if scene.robot is None or scene.target is None:
        raise ValueError("the scene needs a robot (start_robot) and a target")
    decoders = decoders or Decoders()
    settings = settings or TrialSettings()
    task = task or ARM_TASK
    params = params or scheme_params(method, decoders)
    robot = scene.robot
    q_start = robot.joint_state().q_rad.copy()
    log.add(0.0, "trial_start", method=method, subject=subject, trial=trial,
            layout=scene.layout, target=int(scene.target),
            target_class=scene.objects[scene.target].class_name, q=q_start)
    stages: dict[str, StageRecord] = {}
    run = _Positioning(BASELINE_SCHEMES[method], params, decoders, task, scene, rng, log,
                       sample_s)
    result: TrialResult | None = None
    try:
        q_goal, cfg = goal_configuration(scene, settings, rng)
    except (RobotError, NoGrasp) as err:
        run.reason = "IK failure" if isinstance(err, RobotError) else "no grasp"
        log.add(0.0, "message", text=f"no goal for the target: {err}")
    else:
        run.run(q_start, q_goal)
    metrics = [(start, ep.metrics()) for start, ep in run.episodes]
    in_band = all(m.success for _, m in metrics)
    if run.reason is None and not in_band:
        outside = [ep.link for (_, ep), (_, m) in zip(run.episodes, metrics, strict=True)
                   if not m.success]
        pos_reason = "link(s) " + ", ".join(map(str, outside)) + " outside the 2% band"
    else:
        pos_reason = run.reason
    stages["positioning"] = StageRecord(run.reason is None and in_band, float(run.t),
                                        reason=pos_reason)
    log.add(run.t, "stage", name="positioning", success=stages["positioning"].success,
            time_s=run.t, reason=pos_reason)
    t = run.t
    if run.reason is None:
        reached = robot.tool_pose()[:3, 3]
        tcp = reached - settings.pregrasp_m * _UP
        at_reached = replace(cfg, tcp_m=tcp, point_m=cfg.point_m + (tcp - cfg.tcp_m))
        result = run_execution(scene, at_reached, settings, rng=rng)
        for m in result.motions:
            log.add(t, "robot", name=m.name, duration_s=m.duration_s, q=m.q_end_rad)
            t += m.duration_s
        t = run.t + result.simulated_s
        stages["grasping"] = StageRecord(result.success, result.simulated_s,
                                         reason=result.reason)
        log.add(t, "stage", name="grasping", success=result.success,
                time_s=result.simulated_s, reason=result.reason)
    success = bool(result is not None and result.success)
    wrong = sum(ep.wrong_selections + ep.wrong_directions for _, ep in run.episodes)
    bci_correct = run.reason is None and in_band and wrong == 0
    settled = [start + m.settling_time_s for start, m in metrics]
    settling = (float(max(settled)) if run.reason is None and settled
                and np.all(np.isfinite(settled)) else None)
    record = TrialRecord(
        method=method, subject=subject, trial=trial, success=success,
        bci_correct=bool(bci_correct), online_success=bool(bci_correct and success),
        total_s=float(t), stages=stages,
        sse_pct=mean_or_none([m.sse_pct for _, m in metrics]),
        settling_s=settling,
        overshoot_pct=mean_or_none([m.overshoot_pct for _, m in metrics]),
        windows=run.windows, windows_correct=run.windows_correct,
        reason=None if success else (result.reason if result is not None else pos_reason))
    if not success:
        log.add(t, "failure", reason=record.reason)
    log.add(t, "trial_end", **record.as_event())
    return record
