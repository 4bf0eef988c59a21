"""Algorithms 2 and 3 on scripted decoder outputs, the user's intent, records and tables."""

from __future__ import annotations

import numpy as np
import pytest

from system.online.localization import PAN, TILT, Localizer
from system.online.records import EventLog, StageRecord, TrialRecord, read_log, read_records
from system.online.selection import Flash, choose, flash_sequence
from system.online.tables import table_4_6, table_4_7, table_4_8
from system.online.user import TILT_UP_SIGN, mi_intent


def test_localizer_follows_algorithm_2():
    loc = Localizer()
    assert loc.selected == PAN
    step = loc.update("left")
    assert (step.joint, step.direction, step.done) == (PAN, 1, False)
    step = loc.update("feet")  # toggle pan -> tilt, no motion
    assert (step.selected, step.direction) == (TILT, 0)
    assert loc.update("right").direction == -1
    assert not loc.update("rest").done  # count 2
    assert loc.update("unsure").done  # count 3 > 2: two consecutive windows without MI
    with pytest.raises(RuntimeError):
        loc.update("left")


def test_localizer_mi_resets_the_no_mi_count():
    loc = Localizer()
    for label in ("rest", "left", "rest", "feet", "rest"):
        assert not loc.update(label).done
    assert loc.selected == TILT
    assert loc.update("rest").done
    with pytest.raises(ValueError, match="unknown MI label"):
        Localizer().update("tongue")


def test_flash_sequence_is_repeated_permutations():
    rng = np.random.default_rng(0)
    seq = flash_sequence(4, 3, 0.5, rng)
    assert len(seq) == 12
    for r in range(3):
        assert sorted(f.index for f in seq[4 * r:4 * r + 4]) == [0, 1, 2, 3]
    assert np.allclose([f.onset_s for f in seq], np.arange(12) * 0.5)


def test_choose_picks_the_highest_mean_and_returns_none_without_p300():
    flashes = [Flash(0.5 * k, k % 3) for k in range(6)]
    probs = [0.2, 0.9, 0.1, 0.3, 0.7, 0.2]  # object 1: mean 0.8
    choice = choose(flashes, probs, 3, 0.5)
    assert choice.index == 1 and choice.scores == pytest.approx((0.25, 0.8, 0.15))
    assert choose(flashes, [0.1] * 6, 3, 0.5).index is None  # Algorithm 3: back to the start
    with pytest.raises(ValueError):
        choose(flashes, probs[:-1], 3)


def test_user_intent():
    q = np.zeros(6)
    aim = np.zeros(6)
    aim[0] = np.radians(20)
    assert mi_intent(q, aim, PAN, False, np.radians(4)) == "left"  # anticlockwise pan
    assert mi_intent(q, -aim, PAN, False, np.radians(4)) == "right"
    assert mi_intent(q, aim, TILT, False, np.radians(4)) == "feet"  # pan needed, tilt selected
    assert mi_intent(q, aim, PAN, True, np.radians(4)) == "rest"  # wholly in view
    tilt = np.zeros(6)
    tilt[4] = TILT_UP_SIGN * np.radians(10)
    assert mi_intent(q, tilt, TILT, False, np.radians(4)) == "left"  # tilt up


def _record(method: str, subject: int, trial: int, ok: bool) -> TrialRecord:
    stages = {"localization": StageRecord(True, 7.0), "selection": StageRecord(ok, 3.0)}
    if ok:
        stages |= {"positioning": StageRecord(True, 1.0), "grasping": StageRecord(True, 5.0)}
    return TrialRecord(method, subject, trial, success=ok, bci_correct=ok, online_success=ok,
                       total_s=16.0 if ok else 10.0, stages=stages,
                       sse_pct=0.1 if ok else None, settling_s=15.0 if ok else None,
                       overshoot_pct=0.0 if ok else None, reason=None if ok else "wrong object")


def test_tables_from_logs_match_the_records(tmp_path):
    records = [_record("proposed", s, k, ok=(k != 1)) for s in (1, 2) for k in range(4)]
    paths = []
    for r in records:
        log = EventLog()
        log.add(0.0, "trial_start", method=r.method, subject=r.subject, trial=r.trial)
        log.add(r.total_s, "trial_end", **r.as_event())
        paths.append(log.write(tmp_path / f"sub-{r.subject}_trial-{r.trial}.jsonl"))
    back = read_records(paths)
    assert back == records
    assert table_4_6(back) == table_4_6(records)
    t6 = table_4_6(back)[0]
    assert t6["success_pct"] == pytest.approx(75.0) and t6["never_settled"] == 2
    t7 = table_4_7(back)
    assert [r["subject"] for r in t7] == [1, 2, "avg"]
    assert t7[-1]["proposed_acc_sys"] == pytest.approx(75.0)
    assert t7[0]["proposed_thesis_acc_bci"] == 85.41
    t8 = {r["module"]: r for r in table_4_8(back)}
    assert t8["selection"]["success_pct"] == pytest.approx(75.0)
    assert t8["grasping"]["trials"] == 6 and t8["overall"]["time_s"] == pytest.approx(14.5)


def test_read_log_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "kind": "trial_start"}\nnot json\n')
    with pytest.raises(ValueError, match=r"bad.jsonl:2"):
        read_log(bad)
    unfinished = tmp_path / "unfinished.jsonl"
    unfinished.write_text('{"t": 0, "kind": "trial_start"}\n')
    with pytest.raises(ValueError, match="no trial_end"):
        read_log(unfinished)
