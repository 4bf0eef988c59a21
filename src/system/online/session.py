"""One online trial of the vision-assisted BCI (4.2): locating, choosing, grasping.

1. **Localization** (Algorithm 2, :mod:`~system.online.localization`): after each cue the
   user imagines for one MI window; the decoder's label turns or toggles the selected
   joint by ``pan_step_deg``/``tilt_step_deg``; two windows without MI end the phase. It
   succeeds if the target is then wholly in the camera's image.
2. **Selection** (Algorithm 3, :mod:`~system.online.selection`): the perception finds the
   objects; their mask centroids (eq. 4.3) flash; the P300 decoder chooses. It succeeds
   if the chosen detection covers the target. No P300: back to the start.
3. **Positioning and grasping** (4.3.3): :func:`system.grasping.trial.run_grasp` with the
   chosen class and the centroid's 3-D point (eq. 4.4).

EEG reaches the decoders through an :class:`EEGLink` (the simulated user directly, or an
LSL stream, :mod:`~system.online.streamed`). The trial's clock is simulated seconds: the
EEG blocks' durations and the robot's motions; the machine's own time is measured apart
(:mod:`~system.online.benchmark`). Retakes (Table 4.6, "subjects are allowed to retake
their decision if their intent is miss-classified") repeat a failed localization or
selection up to ``max_retakes`` times; the record keeps whether every stage succeeded at
its first attempt (Table 4.7's online protocol).

If the EEG stream stops, the link raises :class:`StreamInterrupted`: the robot holds
still, the view says so, and the window is taken again when data returns; a stream that
does not return within its give-up time ends the trial as failed ("EEG stream lost").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from system.control.metrics import trace_metrics
from system.grasping.perception import PerceivedObject, Perception, centroid_point
from system.grasping.poses import aim_camera, grasp_ik, look_down_ik
from system.grasping.predictors import GraspPredictor
from system.grasping.scene import GraspScene
from system.grasping.settings import TrialSettings
from system.grasping.trial import TrialResult, run_grasp
from system.online.decoding import UNSURE, WindowDecoder
from system.online.localization import NO_MI, PAN, Localizer
from system.online.records import EventLog, StageRecord, TrialRecord
from system.online.selection import Flash, choose, flash_sequence
from system.online.user import TILT_UP_SIGN
from system.robot.errors import RobotError
from system.robot.kinematics import tcp_pose

LOST = "EEG stream lost"


class StreamInterrupted(RuntimeError):
    """The EEG stream stopped for longer than ``after_s``; ``lost`` if it never returned."""

    def __init__(self, after_s: float, lost: bool) -> None:
        super().__init__(f"no EEG for {after_s:.1f} s" + (" (gave up)" if lost else ""))
        self.after_s, self.lost = after_s, lost


class EEGLink(Protocol):
    """Where the system's EEG comes from; each call returns the block's samples, (n_ch, n)
    volts, and what the user meant (scoring only; never shown to the decoders; ``"unknown"``
    / ``None`` from a real amplifier)."""

    ch_names: list[str]
    sfreq: float

    def locating(self, view: dict, imagery_s: float, duration_s: float
                 ) -> tuple[np.ndarray, str]: ...

    def selecting(self, view: dict, flashes: list[Flash], lead_s: float, duration_s: float
                  ) -> tuple[np.ndarray, bool | None]: ...

    def idle(self, duration_s: float) -> np.ndarray: ...


@dataclass(frozen=True)
class OnlineSettings:
    """Named parameters of an online trial (ours where the thesis gives none).

    ``pan_step_deg``/``tilt_step_deg``: one MI command's turn; ``pause_s``: from a window's
    end to the next cue (the arm moves meanwhile); ``max_windows``: locating windows before
    the phase is given up; ``start_offset_deg``: the camera starts turned away from the
    target by this much in pan and tilt (uniform in [lo, hi], random sign), so that
    localization has work to do; ``repetitions``/``soa_s``/``lead_s``: the flash sequence
    (as in training, 4.5.2); ``mi_min_probability``/``p300_min_probability``: below these a
    decoder is unsure (no motion) or no P300 was detected; ``max_retakes``: Table 4.6's
    retakes per BCI stage; ``edge_px``: a target touching the image border this closely is
    not wholly in view.
    """

    pan_step_deg: float = 10.0
    tilt_step_deg: float = 5.0
    pause_s: float = 1.0
    max_windows: int = 20
    start_offset_deg: tuple[float, float] = (15.0, 35.0)
    tilt_offset_deg: tuple[float, float] = (5.0, 12.0)
    repetitions: int = 3
    soa_s: float = 0.5
    lead_s: float = 0.5
    mi_min_probability: float = 0.4
    p300_min_probability: float = 0.5
    max_retakes: int = 2
    edge_px: int = 2
    grasp: TrialSettings = field(default_factory=TrialSettings)


def objects_in_view(scene: GraspScene, segmentation: np.ndarray, edge_px: int) -> dict[int, bool]:
    """What the monitor shows: the objects in the image and whether each is wholly in it
    (no pixel within ``edge_px`` of the border)."""
    inner = np.zeros_like(segmentation, dtype=bool)
    inner[edge_px:-edge_px, edge_px:-edge_px] = True
    out = {}
    for body in scene.objects:
        mask = segmentation == body
        if mask.any():
            out[int(body)] = bool(not (mask & ~inner).any())
    return out


class OnlineTrial:
    """The state of one running online trial (see :func:`run_online_trial`)."""

    def __init__(self, scene: GraspScene, link: EEGLink, mi: WindowDecoder,
                 p300: WindowDecoder, perception: Perception, predictor: GraspPredictor,
                 settings: OnlineSettings, rng: np.random.Generator, log: EventLog,
                 on_view: Callable[[dict], None] | None = None) -> None:
        if scene.robot is None or scene.target is None:
            raise ValueError("the scene needs a robot (start_robot) and a target")
        self.scene, self.robot, self.link = scene, scene.robot, link
        self.mi, self.p300, self.perception, self.predictor = mi, p300, perception, predictor
        self.s, self.rng, self.log = settings, rng, log
        self.on_view = on_view or (lambda state: None)
        self.t = 0.0
        self.windows = self.windows_correct = 0
        self.trace_t: list[np.ndarray] = []
        self.trace_q: list[np.ndarray] = []
        self.machine_s: dict[str, float] = {"decoding": 0.0, "detection": 0.0,
                                            "grasp network": 0.0, "kinematics": 0.0}

    # --- plumbing ------------------------------------------------------------------------
    def feed(self, block: np.ndarray) -> int:
        """Give both decoders a block; returns the absolute sample index of its start."""
        start = self.mi.n_seen
        clock = time.perf_counter()
        self.mi.feed(block)
        self.p300.feed(block)
        self.machine_s["decoding"] += time.perf_counter() - clock
        self.log.add(self.t, "eeg", samples=int(block.shape[1]))
        return start

    def show(self, **state) -> None:
        self.on_view({"t_s": self.t, **state})  # a state's own t_s (a flash) wins

    def wait_eeg(self, call: Callable[[], tuple]) -> tuple:
        """Run a link call; while the stream is interrupted the arm holds still and the
        view says so; a lost stream ends the trial."""
        while True:
            try:
                return call()
            except StreamInterrupted as gap:
                self.log.add(self.t, "stream", state="lost" if gap.lost else "interrupted",
                             after_s=gap.after_s)
                self.show(phase="paused", message=f"{LOST} - robot holding")
                if gap.lost:
                    raise
                self.t += gap.after_s

    def move(self, name: str, q: np.ndarray) -> float:
        """Move the arm (refused moves raise before anything moves); returns the motion's
        simulated duration and keeps its trace."""
        motion = self.robot.move_joints(q, speed_fraction=self.s.grasp.speed_fraction)
        m = motion.measured
        self.add_trace(m.t_s, m.q_rad)
        duration = float(m.t_s[-1])
        self.log.add(self.t, "robot", name=name, duration_s=duration, q=m.q_rad[-1])
        return duration

    def add_trace(self, t_s: np.ndarray, q_rad: np.ndarray) -> None:
        self.trace_t.append(self.t + np.asarray(t_s) - float(t_s[0]))
        self.trace_q.append(np.asarray(q_rad))

    def view(self) -> tuple[dict[int, bool], object]:
        frame = self.robot.camera_frame()
        return objects_in_view(self.scene, frame.segmentation, self.s.edge_px), frame

    # --- Algorithm 2 -------------------------------------------------------------------
    def localize(self) -> StageRecord:
        start_t = self.t
        loc = Localizer()
        imagery_s = self.mi.window_s
        target = self.scene.target
        aim = aim_camera(self.scene.workcell.world_to_base(self.scene.position_m(target)))
        steps = {PAN: np.radians(self.s.pan_step_deg), 5: np.radians(self.s.tilt_step_deg)}
        for _ in range(self.s.max_windows):
            visible, frame = self.view()
            q = self.robot.joint_state().q_rad
            user_view = {"visible": visible, "q": q.tolist(), "aim": aim.tolist(),
                         "selected": loc.selected}
            self.log.add(self.t, "cue", phase="localization", action="start_mi",
                         selected=loc.selected)
            self.show(phase="locating", camera=frame, selected_joint=loc.selected)
            block, intent = self.wait_eeg(lambda v=user_view: self.link.locating(
                v, imagery_s, imagery_s))
            onset = self.feed(block)
            clock = time.perf_counter()
            decision = self.mi.decide([onset])[0]
            self.machine_s["decoding"] += time.perf_counter() - clock
            self.t += imagery_s
            label = decision.label
            meant = "no MI" if intent == "rest" else intent
            said = "no MI" if label in NO_MI else label
            if intent != "unknown":  # a real amplifier's windows are decoded, not scored
                self.windows += 1
                self.windows_correct += int(meant == said)
            self.log.add(self.t, "decoded", stage="localization", label=label, intent=intent,
                         probabilities=decision.probabilities)
            step = loc.update(label)
            self.show(phase="locating", camera=frame, selected_joint=step.selected,
                      command=said if label != UNSURE else "unsure (no motion)",
                      probability=decision.probability)
            motion_s = 0.0
            if step.direction:
                q_new = q.copy()
                sign = 1.0 if step.joint == PAN else TILT_UP_SIGN
                q_new[step.joint - 1] += step.direction * sign * steps[step.joint]
                clock = time.perf_counter()
                try:
                    motion_s = self.move(f"turn joint {step.joint}", q_new)
                except RobotError as err:
                    self.log.add(self.t, "message", text=f"joint {step.joint}: {err}")
                self.machine_s["kinematics"] += time.perf_counter() - clock
            self.log.add(self.t, "joint", selected=step.selected,
                         q=self.robot.joint_state().q_rad)
            pause = max(self.s.pause_s, motion_s)
            self.feed(self.wait_eeg(lambda p=pause: (self.link.idle(p),))[0])
            self.t += pause
            if step.done:
                break
        visible, _ = self.view()
        ok = bool(visible.get(int(target), False))
        reason = None if ok else ("the target is not wholly in view" if loc.done
                                  else f"no end after {self.s.max_windows} windows")
        return StageRecord(ok, self.t - start_t, reason=reason)

    # --- Algorithm 3 -------------------------------------------------------------------
    def select(self) -> tuple[StageRecord, PerceivedObject | None, np.ndarray | None]:
        start_t = self.t
        frame = self.robot.camera_frame()
        clock = time.perf_counter()
        found = [f for f in self.perception(frame, self.scene) if f.mask.any()]
        camera = self.robot.camera_pose()
        centroids = [centroid_point(f.mask, frame, camera) for f in found]
        self.machine_s["detection"] += time.perf_counter() - clock
        pairs = [(f, c) for f, c in zip(found, centroids, strict=True) if c is not None]
        self.log.add(self.t, "detections", classes=[f.class_name for f, _ in pairs],
                     centroids=[[c.u_px, c.v_px] for _, c in pairs])
        if not pairs:
            return StageRecord(False, self.t - start_t, reason="no detection"), None, None
        flashes = flash_sequence(len(pairs), self.s.repetitions, self.s.soa_s, self.rng)
        seg = frame.segmentation
        under = [int(seg[min(int(round(c.v_px)), seg.shape[0] - 1),
                         min(int(round(c.u_px)), seg.shape[1] - 1)]) for _, c in pairs]
        duration = self.s.lead_s + len(flashes) * self.s.soa_s + self.p300.window_s
        user_view = {"flash_bodies": under}
        for f in flashes:
            self.log.add(self.t + self.s.lead_s + f.onset_s, "flash", index=f.index,
                         body=under[f.index])
        for f in flashes:
            self.show(phase="choosing", camera=frame, t_s=self.t + self.s.lead_s + f.onset_s,
                      centroids=[(c.u_px, c.v_px) for _, c in pairs], flashing=f.index)
        block, attended = self.wait_eeg(lambda: self.link.selecting(
            user_view, flashes, self.s.lead_s, duration))
        start = self.feed(block)
        onsets = [start + int(round((self.s.lead_s + f.onset_s) * self.p300.sfreq))
                  for f in flashes]
        clock = time.perf_counter()
        decisions = self.p300.decide(onsets)
        self.machine_s["decoding"] += time.perf_counter() - clock
        target_p = [d.probabilities.get("target", 0.0) for d in decisions]
        choice = choose(flashes, target_p, len(pairs), self.s.p300_min_probability)
        self.t += duration
        target_mask = seg == self.scene.target
        correct = choice.index is not None and bool(
            (pairs[choice.index][0].mask & target_mask).any())
        if attended is not None:
            self.windows += 1
            self.windows_correct += int(correct == attended)
        self.log.add(self.t, "choice", index=choice.index, scores=choice.scores,
                     attended=attended, correct=correct)
        self.show(phase="choosing", camera=frame, centroids=[(c.u_px, c.v_px) for _, c in pairs],
                  chosen=choice.index,
                  command="no P300" if choice.index is None else f"object {choice.index + 1}",
                  probability=max(choice.scores))
        if choice.index is None:
            return StageRecord(False, self.t - start_t, reason="no P300"), None, None
        chosen, centroid = pairs[choice.index]
        reason = None if correct else "wrong object"
        return StageRecord(correct, self.t - start_t, reason=reason), chosen, centroid.point_m

    # --- the whole trial ---------------------------------------------------------------
    def grasp(self, chosen: PerceivedObject, point_m: np.ndarray
              ) -> tuple[StageRecord, StageRecord, TrialResult]:
        q_before = self.robot.joint_state().q_rad
        result = run_grasp(self.scene, chosen.class_name, point_m, self.predictor,
                           self.s.grasp, rng=self.rng)
        self.machine_s["grasp network"] += result.timings_s.get("predict", 0.0)
        self.machine_s["kinematics"] += ik_time_s(point_m, result, self.s.grasp, q_before)
        positioning_s, grasping_s = 0.0, 0.0
        for m in result.motions:
            if m.t_s is not None:
                self.add_trace(m.t_s, m.q_rad)
            self.log.add(self.t, "robot", name=m.name, duration_s=m.duration_s, q=m.q_end_rad)
            if m.name == "to delta_z above the target":
                positioning_s += m.duration_s
            else:
                grasping_s += m.duration_s
            self.t += m.duration_s
        hold_s = result.simulated_s - sum(m.duration_s for m in result.motions)
        self.t += hold_s
        grasping_s += hold_s
        positioned = result.stage != "stage 1"
        pos = StageRecord(positioned, positioning_s,
                          reason=None if positioned else result.reason)
        grp = StageRecord(result.success, grasping_s, reason=result.reason)
        return pos, grp, result


def ik_time_s(point_m: np.ndarray, result: TrialResult, settings: TrialSettings,
              q_ref: np.ndarray) -> float:
    """Machine time of the trial's inverse kinematics: the look-down pose and, if the grasp
    was configured, the approach and lift poses, solved again and timed (the trial's own
    wall time is mostly the physics of the simulated arm, which a real arm does not cost)."""
    clock = time.perf_counter()
    try:
        q = look_down_ik(point_m, settings.delta_z_m, settings.look_down_tilt_rad, q_ref)
        cfg = result.configuration
        if cfg is not None:
            up = np.array([0.0, 0.0, 1.0])
            heights = np.concatenate([np.linspace(settings.pregrasp_m, 0.0, 1 + max(
                1, math.ceil(settings.pregrasp_m / settings.approach_step_m))),
                np.linspace(0.0, settings.lift_m, 1 + max(
                    1, math.ceil(settings.lift_m / settings.approach_step_m)))[1:]])
            closing = cfg.closing_dir
            for h in heights:
                q, closing = grasp_ik(cfg.tcp_m + h * up, closing, q)
    except RobotError:
        pass  # the trial failed at the same pose; its time so far counts
    return time.perf_counter() - clock


def response_metrics(t_s: np.ndarray, q_rad: np.ndarray, goal_m: np.ndarray,
                     end_s: float) -> tuple[float | None, float | None, float | None]:
    """4.7.4's steady-state error (%), settling time (s) and peak overshoot (%) of the
    TCP's position over the trial: its progress along the line from its start to the grasp
    point ``goal_m``, up to ``end_s`` (the gripper closing)."""
    keep = t_s <= end_s + 1e-9
    t, q = t_s[keep], q_rad[keep]
    if len(t) < 2:
        return None, None, None
    p = np.array([tcp_pose(qi)[:3, 3] for qi in q])
    span = goal_m - p[0]
    length = float(np.linalg.norm(span))
    if length < 1e-6:
        return None, None, None
    progress = (p - p[0]) @ span / length**2
    m = trace_metrics(t, progress, 0.0, 1.0)
    sse = float(np.linalg.norm(p[-1] - goal_m) / length * 100)
    settling = m.settling_time_s if np.isfinite(m.settling_time_s) else None
    return sse, settling, m.overshoot_pct


def run_online_trial(scene: GraspScene, link: EEGLink, mi: WindowDecoder, p300: WindowDecoder,
                     perception: Perception, predictor: GraspPredictor, *, subject: int,
                     trial: int, settings: OnlineSettings | None = None,
                     rng: np.random.Generator | None = None, log: EventLog | None = None,
                     on_view: Callable[[dict], None] | None = None,
                     method: str = "proposed") -> tuple[TrialRecord, EventLog, dict[str, float]]:
    """Run one online trial of the proposed system and return its record, its event log
    and the machine time per module (s).

    Parameters
    ----------
    scene : GraspScene
        Objects, target (the object the simulated user wants) and robot.
    link : EEGLink
        The EEG source (:class:`~system.online.direct.DirectLink` or an LSL stream).
    mi, p300 : WindowDecoder
        The decoders of Algorithms 2 and 3, fed the same stream.
    perception, predictor
        The object detector (or simulator truth) and stage 2's grasp predictor.
    subject, trial : int
        Written into the record.
    settings : OnlineSettings, optional
    rng : numpy Generator, optional
        The start posture's offset and the flash orders (default seed 0).
    log : EventLog, optional
        Appended to (a new one by default).
    on_view : callable, optional
        Called with each displayed state (the live view, :mod:`~system.online.view`).
    method : str
        The record's method name.

    Returns
    -------
    (TrialRecord, EventLog, dict)
    """
    s = settings or OnlineSettings()
    rng = rng if rng is not None else np.random.default_rng(0)
    log = log if log is not None else EventLog()
    run = OnlineTrial(scene, link, mi, p300, perception, predictor, s, rng, log, on_view)
    robot = scene.robot
    q0 = robot.joint_state().q_rad.copy()
    q0[0] += np.radians(rng.uniform(*s.start_offset_deg)) * rng.choice([-1.0, 1.0])
    q0[4] += np.radians(rng.uniform(*s.tilt_offset_deg)) * rng.choice([-1.0, 1.0])
    robot.move_joints(q0, speed_fraction=1.0)  # the start posture; not part of the trial
    log.add(0.0, "trial_start", method=method, subject=subject, trial=trial,
            layout=scene.layout, target=int(scene.target),
            target_class=scene.objects[scene.target].class_name, q=q0)
    run.add_trace(np.array([0.0, 1e-3]), np.stack([q0, q0]))
    stages: dict[str, StageRecord] = {}
    first_ok = True
    result: TrialResult | None = None
    reason: str | None = None
    try:
        chosen = point = None
        for attempt in range(1, s.max_retakes + 2):
            loc = run.localize()
            loc.attempts = attempt
            prev = stages.get("localization")
            if prev is not None:
                loc.time_s += prev.time_s
            stages["localization"] = loc
            log.add(run.t, "stage", name="localization", success=loc.success,
                    time_s=loc.time_s, reason=loc.reason, attempt=attempt)
            first_ok &= loc.success and attempt == 1
            if not loc.success:
                continue
            sel, chosen, point = run.select()
            prev = stages.get("selection")
            if prev is not None:
                sel.time_s += prev.time_s
                sel.attempts = prev.attempts + 1
            stages["selection"] = sel
            log.add(run.t, "stage", name="selection", success=sel.success, time_s=sel.time_s,
                    reason=sel.reason, attempt=sel.attempts)
            first_ok &= sel.success and sel.attempts == 1
            if sel.success:
                break
            chosen = None
        bci_ok = first_ok
        if chosen is None:
            last = stages.get("selection") or stages["localization"]
            reason = last.reason
        else:
            pos, grp, result = run.grasp(chosen, point)
            stages["positioning"] = pos
            log.add(run.t, "stage", name="positioning", success=pos.success,
                    time_s=pos.time_s, reason=pos.reason)
            if pos.success:
                stages["grasping"] = grp
                log.add(run.t, "stage", name="grasping", success=grp.success,
                        time_s=grp.time_s, reason=grp.reason)
            reason = result.reason
    except StreamInterrupted:
        bci_ok, reason = False, LOST
        log.add(run.t, "failure", reason=LOST)
    success = bool(result is not None and result.success)
    sse = settling = overshoot = None
    if result is not None and result.configuration is not None and run.trace_t:
        t_all, q_all = np.concatenate(run.trace_t), np.concatenate(run.trace_q)
        closing = [e["t"] + e["duration_s"] for e in log.of_kind("robot")
                   if e["name"].startswith("approach")]
        end_s = max(closing) if closing else float(t_all[-1])
        goal = result.configuration.tcp_m
        sse, settling, overshoot = response_metrics(t_all, q_all, np.asarray(goal), end_s)
    record = TrialRecord(
        method=method, subject=subject, trial=trial, success=success,
        bci_correct=bool(bci_ok), online_success=bool(first_ok and success),
        total_s=run.t, stages=stages, sse_pct=sse, settling_s=settling, overshoot_pct=overshoot,
        windows=run.windows, windows_correct=run.windows_correct,
        reason=None if success else (reason or "failed"))
    if not success:
        log.add(run.t, "failure", reason=record.reason)
    log.add(run.t, "trial_end", **record.as_event())
    run.show(phase="done", message="grasped" if success else f"failed: {record.reason}")
    return record, log, run.machine_s
