"""Split units that hold every class: a PhysioNet EEGMMIDB layout written by the test (six
imagery runs of subject 1, left/right in runs 4/8/12, feet in runs 6/10/14), grouped into
sessions by the data description; the named error for units without a class, the stratified
fall-back, and ``runs: null`` as one run per held-out unit."""

from __future__ import annotations

import csv
from pathlib import Path

import mne
import numpy as np
import pytest
from hydra.utils import instantiate
from test_recordings import PHYSIONET_LABELS, _export, _synthetic_raw

from eegnets.epochs import Paradigm, SubjectEpochs, load_subject_epochs
from eegnets.recordings import RecordingFiles
from eegnets.splits import (
    MissingClassError,
    check_units,
    held_out_units,
    resolve_protocol,
    resolve_runs,
)
from eegnets.training import run_experiment

LEFT_RIGHT_RUNS, FEET_RUNS = (4, 8, 12), (6, 10, 14)
PAIRS = list(zip(LEFT_RIGHT_RUNS, FEET_RUNS, strict=True))  # the sessions of the description
# EEGMMIDB codes: runs 4/8/12 T1 left fist, T2 right fist; runs 6/10/14 T1 both fists,
# T2 feet; T0 rest. Synthetic "left" trials stand in for both fists in the feet runs.
LEFT_RIGHT_CODES = {"left": "T1", "right": "T2", "rest": "T0"}
FEET_CODES = {"left": "T1", "feet": "T2", "rest": "T0"}
FAST = ["data.subjects=[1]", "trainer.max_epochs=1"]


@pytest.fixture(scope="module")
def eegmmidb(tmp_path_factory) -> Path:
    """S001/S001R04.edf ... S001R14.edf at 160 Hz with PhysioNet's labels and codes."""
    root = tmp_path_factory.mktemp("eegmmidb")
    for run in LEFT_RIGHT_RUNS:
        _export(_synthetic_raw(("left", "right", "rest"), 160.0, run),
                root / "S001" / f"S001R{run:02d}.edf", PHYSIONET_LABELS, LEFT_RIGHT_CODES)
    for run in FEET_RUNS:
        _export(_synthetic_raw(("left", "feet", "rest"), 160.0, run),
                root / "S001" / f"S001R{run:02d}.edf", PHYSIONET_LABELS, FEET_CODES)
    return root


def _scored(root: Path, run: int) -> int:
    """Trials of the scored classes in a written file, counted from its annotations."""
    codes = mne.io.read_raw_edf(root / "S001" / f"S001R{run:02d}.edf",
                                verbose="error").annotations.description
    return int(np.isin(codes, ["T1", "T2"]).sum() if run in LEFT_RIGHT_RUNS
               else (codes == "T2").sum())


def _epochs(cfg) -> SubjectEpochs:
    return load_subject_epochs(instantiate(cfg.data.source), 1,
                               Paradigm.from_config(cfg.data.paradigm))


def _csv(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def test_one_file_per_unit_is_refused_before_training(eegmmidb, compose_train, tmp_path):
    cfg = compose_train(["data=physionet_mi", f"data.root={eegmmidb}",
                         "data.source.sessions=null", *FAST])
    epochs = _epochs(cfg)
    assert len(np.unique(epochs.session)) == 6          # the old grouping: one unit per file
    out = tmp_path / "run"
    with pytest.raises(MissingClassError) as err:
        run_experiment(cfg, out)
    message = str(err.value)
    assert message.startswith("subject 1, protocol 'session'")
    assert "S001R04.edf: the test part has no ['feet'] trials" in message
    assert "S001R06.edf: the test part has no ['left', 'right'] trials" in message
    for run in (*LEFT_RIGHT_RUNS, *FEET_RUNS):
        assert f"S001R{run:02d}.edf: the test part" in message   # every failing unit named
    assert "data.split.on_missing_class=stratified" in message
    assert not (out / "checkpoints").exists() and not (out / "metrics.csv").exists()


def test_sessions_pair_each_left_right_run_with_its_feet_run(eegmmidb, compose_train):
    cfg = compose_train(["data=physionet_mi", f"data.root={eegmmidb}", *FAST])
    epochs = _epochs(cfg)
    assert epochs.session_labels == [f"session {i} (S001R{a:02d}.edf, S001R{b:02d}.edf)"
                                     for i, (a, b) in enumerate(PAIRS, start=1)]
    for session, (a, b) in enumerate(PAIRS, start=1):
        in_session = epochs.y[epochs.session == session]
        assert len(in_session) == _scored(eegmmidb, a) + _scored(eegmmidb, b)
        assert sorted(set(np.array(epochs.class_names)[in_session])) == [
            "feet", "left", "right"]
    check_units(epochs, "session")                      # passes: no error
    assert held_out_units(epochs, "session") == epochs.session_labels


def test_a_session_without_a_class_is_named_by_its_files(eegmmidb, compose_train):
    cfg = compose_train(["data=physionet_mi", f"data.root={eegmmidb}", *FAST,
                         "data.source.sessions.1=[4,8]", "data.source.sessions.2=[6,10]"])
    with pytest.raises(MissingClassError, match=r"session 1 \(S001R04.edf, S001R08.edf\): the "
                                                r"test part has no \['feet'\] trials.*"
                                                r"session 2 \(S001R06.edf, S001R10.edf\): the "
                                                r"test part has no \['left', 'right'\]"):
        resolve_protocol(_epochs(cfg), "session")


def test_training_runs_once_per_session(eegmmidb, compose_train, tmp_path):
    cfg = compose_train(["data=physionet_mi", f"data.root={eegmmidb}", *FAST])
    assert cfg.runs is None
    result = run_experiment(cfg, tmp_path)
    sizes = [_scored(eegmmidb, a) + _scored(eegmmidb, b) for a, b in PAIRS]
    assert [(r["run"], r["held_out"], r["protocol"]) for r in result.rows] == [
        (0, 1, "session"), (1, 2, "session"), (2, 3, "session")]
    assert [r["n_test"] for r in result.rows] == sizes
    assert result.confusion.sum() == sum(sizes)         # every trial tested exactly once
    subject = _csv(tmp_path / "subjects.csv")[0]
    assert subject["n_test_runs"] == "/".join(map(str, sizes))
    assert float(subject["n_test"]) == pytest.approx(np.mean(sizes))
    assert "1 subjects x 3 runs (session)" in result.table
    assert f"| Test trials/run | {'/'.join(map(str, sizes))} |" in result.table


def test_stratified_fallback_warns_naming_the_units_and_runs(eegmmidb, compose_train,
                                                              tmp_path):
    cfg = compose_train(["data=physionet_mi", f"data.root={eegmmidb}",
                         "data.source.sessions=null", "data.split.on_missing_class=stratified",
                         "data.split.n_folds=3", *FAST])
    with pytest.warns(UserWarning, match=r"S001R06.edf: the test part has no \['left', "
                                         r"'right'\].*falling back to stratified 3-fold"):
        result = run_experiment(cfg, tmp_path)
    assert [(r["protocol"], r["held_out"]) for r in result.rows] == [
        ("kfold", 0), ("kfold", 1), ("kfold", 2)]
    total = sum(_scored(eegmmidb, r) for r in (*LEFT_RIGHT_RUNS, *FEET_RUNS))
    assert sum(r["n_test"] for r in result.rows) == total


def _toy(y: list[int], session: list[int]) -> SubjectEpochs:
    return SubjectEpochs(X=np.zeros((len(y), 2, 5), np.float32), y=np.array(y),
                         session=np.array(session), ch_names=["C3", "C4"],
                         class_names=["left", "right", "feet"], sfreq=200.0, subject=7,
                         session_labels=["A.edf", "B.edf", "C.edf"])


def test_training_part_without_a_class_is_named():
    # feet only in session C: holding out C leaves the training part without feet
    epochs = _toy([0, 1, 0, 1, 0, 1, 2, 0, 1, 2], [1, 1, 1, 2, 2, 2, 3, 3, 3, 3])
    with pytest.raises(MissingClassError, match=r"subject 7.*A.edf: the test part has no "
                                                r"\['feet'\].*C.edf: the training part has "
                                                r"no \['feet'\] trials"):
        check_units(epochs, "session")
    with pytest.raises(ValueError, match="on_missing_class must be one of"):
        resolve_protocol(epochs, "session", on_missing_class="ignore")
    # stratified folds need every class n_folds times: feet has 2 trials for 3 folds
    with pytest.warns(UserWarning, match="falling back"), pytest.raises(
            MissingClassError, match=r"fold \d of 3: the test part has no \['feet'\]"):
        resolve_protocol(epochs, "session", n_folds=3, on_missing_class="stratified")


def test_runs_null_is_one_run_per_unit(compose_train):
    units = ["session 1", "session 2", "session 3"]
    assert resolve_runs(None, units, 1) == 3
    assert resolve_runs(6, units, 1) == 6                # more runs repeat units (new seeds)
    with pytest.warns(UserWarning, match=r"runs=2 tests 2 of its 3.*\['session 3'\]"):
        assert resolve_runs(2, units, 1) == 2
    with pytest.raises(ValueError, match="runs must be a positive integer or null"):
        resolve_runs(0, units, 1)
    # the default experiment: synthetic MI, 5 sessions -> 5 runs per subject, as before
    cfg = compose_train([])
    epochs = _epochs(cfg)
    assert cfg.runs is None and cfg.data.split.protocol == "session"
    assert resolve_runs(cfg.runs, held_out_units(epochs, "session"), 1) == 5
    assert len(held_out_units(epochs, "kfold", n_folds=4)) == 4
    assert held_out_units(epochs, "loso") == ["subject 1"]


def test_sessions_must_cover_each_run_once(tmp_path):
    pattern = "S{subject:03d}/S{subject:03d}R{run:02d}.edf"
    with pytest.raises(ValueError, match=r"run\(s\) \[8\] of data.source.runs .* in no session"):
        RecordingFiles(tmp_path, pattern, runs=[4, 6, 8], n_subjects=1,
                       sessions={"1": [4, 6]})
    with pytest.raises(ValueError, match=r"run 6 is in sessions '1' and '2'"):
        RecordingFiles(tmp_path, pattern, runs=[4, 6], n_subjects=1,
                       sessions={"1": [4, 6], "2": [6]})
    # runs selects the files, sessions groups them: runs of a session left out are not read
    source = RecordingFiles(tmp_path, pattern, runs=[8, 4], n_subjects=1,
                            sessions={"1": [4, 6], "2": [8, 10]})
    assert source.session_names(1) == ["2", "1"]


def test_kfold_runs_partition_the_trials():
    """Every run of a k-fold experiment uses the same folds (split_seed), whatever its own
    seed, so the runs' test folds partition the trials."""
    from eegnets.datamodule import EEGDataModule
    from eegnets.epochs import SubjectEpochs
    from eegnets.projections import IdentityProjection

    rng = np.random.default_rng(0)
    y = np.repeat([0, 1, 2], 10)
    epochs = SubjectEpochs(subject=1, X=rng.standard_normal((30, 2, 8)).astype(np.float32),
                           y=y, session=np.ones(30, dtype=int), ch_names=["C3", "C4"],
                           class_names=["left", "right", "feet"], sfreq=200.0)
    tests = []
    for run in range(5):
        dm = EEGDataModule(epochs, IdentityProjection(), protocol="kfold", run=run,
                           n_folds=5, seed=1000 + run, split_seed=0)
        dm.setup()
        tests.append(dm.test_idx)
    assert np.array_equal(np.sort(np.concatenate(tests)), np.arange(30))
