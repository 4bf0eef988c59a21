"""The manual-planning baselines of Tables 4.6-4.7 on the simulated IRB 120: a trial's record
and log agree and survive a round trip; with perfect decoders every link ends in its 2% band
at the goal and the cube is grasped; a stop decoder that never detects fails the trial
without a command beyond the joint ranges; a link SSVEP never selects ends the trial."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from system.control.metrics import TOLERANCE
from system.control.simulation import Decoders
from system.grasping.scene import generated_scene
from system.grasping.settings import TrialSettings
from system.online.baselines import (
    BASELINE_SCHEMES,
    goal_configuration,
    perfect,
    run_baseline_trial,
)
from system.online.records import METHODS, EventLog, read_log
from system.robot.irb120_spec import joint_limits_rad

SEED = 0  # the single cube of seed 0 is grasped from the goal (Table 4.5's set-up)
PERFECT = Decoders(*(perfect(m) for m in (Decoders().ssvep, Decoders().mi, Decoders().p300,
                                          Decoders().errp)))


@pytest.fixture
def scene():
    s = generated_scene("single", "cube", seed=SEED)
    yield s
    s.close()


def spy_commands(scene) -> list[np.ndarray]:
    """Record every commanded trajectory (N, 6) the robot accepts; a refused command raises
    before anything moves, so these are all that reach the motors."""
    sent, move = [], scene.robot.move_joints

    def recording(q, **kw):
        motion = move(q, **kw)
        sent.append(motion.commanded.q_rad)
        return motion

    scene.robot.move_joints = recording
    return sent


def within_limits(sent: list[np.ndarray]) -> bool:
    lower, upper = joint_limits_rad()
    q = np.concatenate(sent)
    return bool(np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9))


def test_methods_are_the_tables_baselines():
    assert set(BASELINE_SCHEMES) == set(METHODS) - {"proposed"}


def test_unknown_method_is_named(scene):
    with pytest.raises(ValueError, match="'mi_p300'"):
        run_baseline_trial("mi_p300", scene, 1, 0, np.random.default_rng(0), EventLog())


@pytest.mark.parametrize("method", sorted(BASELINE_SCHEMES))
def test_record_and_log_agree(method, scene, tmp_path):
    log = EventLog()
    record = run_baseline_trial(method, scene, 3, 7, np.random.default_rng(11), log)
    kinds = [e["kind"] for e in log.events]
    assert kinds[0] == "trial_start" and kinds[-1] == "trial_end"
    assert kinds.count("trial_end") == 1
    start = log.events[0]
    assert (start["method"], start["subject"], start["trial"]) == (method, 3, 7)
    assert start["target_class"] == "cube"
    times = [e["t"] for e in log.events]
    assert times == sorted(times)  # the log is in time order
    # the stages add up to the trial, and the log's stage events say the same
    assert set(record.stages) <= {"positioning", "grasping"}
    assert "positioning" in record.stages
    assert record.total_s == pytest.approx(sum(s.time_s for s in record.stages.values()))
    for e in log.of_kind("stage"):
        stage = record.stages[e["name"]]
        assert (e["success"], e["time_s"], e["reason"]) == (stage.success, stage.time_s,
                                                          stage.reason)
    decoded = log.of_kind("decoded")
    assert record.windows == len(decoded) >= 3  # at least one selection per link reached
    assert record.windows_correct == sum(e["label"] == e["intent"] for e in decoded)
    assert all(e["stage"] == "positioning" for e in decoded)
    assert record.online_success == (record.bci_correct and record.success)
    assert record.success == (record.stages.get("grasping") is not None
                              and record.stages["grasping"].success)
    assert (record.reason is None) == record.success
    assert record.settling_s is None or 0 < record.settling_s <= record.stages[
        "positioning"].time_s
    lower, upper = joint_limits_rad()
    for e in log.of_kind("robot"):
        assert np.all(np.asarray(e["q"]) >= lower - 1e-3) and np.all(
            np.asarray(e["q"]) <= upper + 1e-3)
    events, read = read_log(log.write(tmp_path / "trial.jsonl"))
    assert read == record
    assert events == log.events


@pytest.mark.parametrize("method", sorted(BASELINE_SCHEMES))
def test_perfect_decoders_reach_the_goal_and_grasp(method, scene):
    # the goal the trial plans: the same scene and the same first draws of the same seed
    other = generated_scene("single", "cube", seed=SEED)
    q_start = other.robot.joint_state().q_rad
    q_goal, _ = goal_configuration(other, TrialSettings(), np.random.default_rng(5))
    other.close()
    sent = spy_commands(scene)
    log = EventLog()
    record = run_baseline_trial(method, scene, 1, 0, np.random.default_rng(5), log, PERFECT)
    positioning = record.stages["positioning"]
    assert positioning.success and positioning.reason is None, positioning.reason
    assert record.bci_correct and record.windows == record.windows_correct
    # each link's last command is inside its 2% band around the goal (links 1-3), and the
    # wrist has the goal's angles (links 4-6)
    last = {}
    for e in log.of_kind("robot"):
        if e["name"].startswith("link "):
            last[int(e["name"].split()[1])] = np.asarray(e["q"])
    moved = [j for j in range(3) if abs(q_goal[j] - q_start[j]) >= 1e-3]
    assert sorted(last) == [j + 1 for j in moved]
    for j in moved:
        band = TOLERANCE * abs(q_goal[j] - q_start[j])
        assert abs(last[j + 1][j] - q_goal[j]) <= band + 2e-3  # + the arm's tracking residual
    final = [e for e in log.of_kind("robot") if e["name"].startswith("link ")][-1]
    np.testing.assert_allclose(final["q"][3:], q_goal[3:], atol=2e-3)
    assert record.sse_pct < 100 * TOLERANCE
    assert record.settling_s is not None
    # the grasp from the reached pose lifts and holds the cube
    assert record.success and record.online_success, record.reason
    assert record.stages["grasping"].time_s > 0
    assert within_limits(sent)


@pytest.mark.parametrize("method", sorted(BASELINE_SCHEMES))
def test_a_stop_never_detected_fails_within_the_limits(method, scene):
    never = replace(PERFECT, p300=replace(PERFECT.p300, tpr=0.0),
                    errp=replace(PERFECT.errp, tpr=0.0))
    sent = spy_commands(scene)
    log = EventLog()
    record = run_baseline_trial(method, scene, 1, 0, np.random.default_rng(5), log, never)
    assert not record.success and not record.online_success and not record.bci_correct
    assert record.reason is not None
    assert not record.stages["positioning"].success
    assert all(e["label"] != "stop" for e in log.of_kind("decoded"))
    assert sent and within_limits(sent)
    if method == "mi_errp":
        # constant speed until a joint would leave its range: the robot refuses, the trial ends
        assert record.reason == "IK failure" and "grasping" not in record.stages
        assert any("outside the joint limits" in e["text"] for e in log.of_kind("message"))
    else:
        # Algorithm 1 without a P300: the speed decays past the target, never reversed
        assert record.overshoot_pct > 100 * TOLERANCE
    assert log.events[-1]["kind"] == "trial_end"


def test_a_link_never_selected_ends_the_trial(scene):
    blind = replace(PERFECT, ssvep=replace(PERFECT.ssvep, tpr=0.0))
    log = EventLog()
    record = run_baseline_trial("ssvep_mi_p300", scene, 1, 0, np.random.default_rng(5), log,
                                blind)
    assert not record.success and "not selected" in record.reason
    assert list(record.stages) == ["positioning"]
    assert record.stages["positioning"].time_s == pytest.approx(60.0)  # ARM_TASK.max_time_s
    assert not log.of_kind("robot") and record.windows == 0
