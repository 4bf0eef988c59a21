"""P300 on real-data layouts: the BNCI 2014-009 (MOABB) and plain-file descriptions, a tiny
file set trained through ``train.py``, and the metrics that matter when targets are a
minority (balanced accuracy, AUC of the target probability) on hand-computed cases."""

from __future__ import annotations

import csv
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import mne
import numpy as np
import pytest
from hydra.utils import instantiate
from sklearn.metrics import balanced_accuracy_score, roc_auc_score

from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.metrics import (
    REJECTED,
    balanced_accuracy,
    confusion_matrix,
    roc_auc,
    scores_from_confusion,
)
from eegnets.synthetic import SyntheticP300

ROOT = Path(__file__).resolve().parents[2]
CODES = {"target": "Target", "nontarget": "NonTarget"}   # the files' annotation names
# BNCI 2014-009's electrodes (dataset description)
BNCI2014_009_CHANNELS = ["Fz", "FCz", "Cz", "CPz", "Pz", "Oz", "F3", "F4", "C3", "C4", "CP3",
                         "CP4", "P3", "P4", "PO7", "PO8"]


# --- metrics ---

def test_balanced_accuracy_hand_computed():
    # TN=45 FP=5 / FN=10 TP=40: recalls 0.9 and 0.8
    assert balanced_accuracy(np.array([[45, 5], [10, 40]])) == pytest.approx(0.85)
    # always "non-target" on 1 target in 5: CA 80 % says little, balanced accuracy 0.5
    cm = np.array([[80, 0], [20, 0]])
    assert scores_from_confusion(cm).ca == pytest.approx(80.0)
    assert balanced_accuracy(cm) == pytest.approx(0.5)
    # rejected trials (last column) are errors of their class: recalls 7/10, 6/10, 10/10
    cm = np.array([[7, 1, 1, 1], [2, 6, 2, 0], [0, 0, 10, 0]])
    assert balanced_accuracy(cm) == pytest.approx((0.7 + 0.6 + 1.0) / 3)
    # a class absent from the test set is left out of the mean
    assert balanced_accuracy(np.array([[3, 1, 0], [0, 0, 0], [0, 1, 1]])) == pytest.approx(
        (0.75 + 0.5) / 2)
    with pytest.raises(ValueError, match="empty"):
        balanced_accuracy(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"\(K, K\) or \(K, K\+1\)"):
        balanced_accuracy(np.ones((2, 4)))


def test_balanced_accuracy_against_scikit_learn():
    rng = np.random.default_rng(0)
    y_true = rng.integers(0, 2, 400)
    y_pred = np.where(rng.random(400) < 0.7, y_true, 1 - y_true)
    assert balanced_accuracy(confusion_matrix(y_true, y_pred, 2)) == pytest.approx(
        balanced_accuracy_score(y_true, y_pred))
    s = scores_from_confusion(confusion_matrix(y_true, y_pred, 2))
    assert balanced_accuracy(confusion_matrix(y_true, y_pred, 2)) == pytest.approx(
        (s.tpr + 1 - s.fpr) / 2)
    # rejections lower it like errors
    y_rej = np.where(y_pred == y_true, y_pred, REJECTED)
    assert balanced_accuracy(confusion_matrix(y_true, y_rej, 2)) == pytest.approx(
        balanced_accuracy(confusion_matrix(y_true, y_pred, 2)))


def test_auc_hand_computed():
    # positives score 0.35 and 0.8, negatives 0.1 and 0.4: of the 4 pairs the positive
    # wins 3 (0.35 > 0.1, 0.8 > 0.1, 0.8 > 0.4) -> 0.75
    assert roc_auc(np.array([0, 0, 1, 1]), np.array([0.1, 0.4, 0.35, 0.8])) == 0.75
    assert roc_auc(np.array([0, 1]), np.array([0.5, 0.5])) == 0.5       # a tie counts 1/2
    assert roc_auc(np.array([1, 0, 0]), np.array([0.9, 0.2, 0.3])) == 1.0
    assert roc_auc(np.array([1, 0, 0]), np.array([0.1, 0.2, 0.3])) == 0.0
    # a constant "non-target" decoder: AUC 0.5 whatever the class ratio
    assert roc_auc(np.r_[np.zeros(80), np.ones(20)].astype(int), np.full(100, 0.1)) == 0.5


def test_auc_against_scikit_learn_and_rank_invariance():
    rng = np.random.default_rng(1)
    y = (rng.random(300) < 0.2).astype(int)
    p = np.clip(0.3 * y + rng.normal(0.4, 0.2, 300), 0, 1).round(2)     # with ties
    assert roc_auc(y, p) == pytest.approx(roc_auc_score(y, p))
    assert roc_auc(y, p) == pytest.approx(roc_auc(y, np.exp(5 * p)))    # only order counts


def test_auc_bad_input_is_reported():
    with pytest.raises(ValueError, match="both classes; y_true has 0 positive"):
        roc_auc(np.array([0, 0]), np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="0 .*and 1 .*labels only"):
        roc_auc(np.array([0, 2]), np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="shapes"):
        roc_auc(np.array([0, 1]), np.array([0.1]))
    with pytest.raises(ValueError, match="non-finite"):
        roc_auc(np.array([0, 1]), np.array([0.1, np.nan]))


# --- BNCI 2014-009 through MOABB ---

class _FakeBNCI2014_009:
    """Stands in for ``moabb.datasets.BNCI2014_009``: its event_id, a stim channel, 256 Hz,
    its electrode names; one subject, two sessions of one run."""

    event_id = {"Target": 2, "NonTarget": 1}
    subject_list = [1]

    def get_data(self, subjects):
        rng = np.random.default_rng(0)
        sessions = {}
        for s in range(2):
            n = int(256 * 12)
            stim = np.zeros(n)
            onsets = np.arange(256, n - 512, 64)              # a flash every 250 ms
            stim[onsets] = np.where(np.arange(len(onsets)) % 6 == 0, 2, 1)
            info = mne.create_info(BNCI2014_009_CHANNELS + ["STI"], 256.0,
                                   ["eeg"] * 16 + ["stim"])
            data = np.vstack([rng.normal(0, 5e-6, (16, n)), stim])
            sessions[str(s)] = {"0": mne.io.RawArray(data, info, verbose="error")}
        return {subjects[0]: sessions}


def test_bnci2014_009_description_composes_and_maps_moabb_events(compose_train):
    cfg = compose_train(["experiment=p300_pca_cnn", "data=bnci2014_009"])
    assert cfg.data.source.dataset == "BNCI2014_009"
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    assert set(paradigm.picks) <= set(BNCI2014_009_CHANNELS) and paradigm.resample
    source = instantiate(cfg.data.source, dataset=_FakeBNCI2014_009())
    epochs = load_subject_epochs(source, 1, paradigm)
    n_flashes = len(np.arange(256, 256 * 12 - 512, 64))
    assert len(epochs) == 2 * n_flashes and sorted(set(epochs.session)) == [1, 2]
    assert int(epochs.y.sum()) == 2 * len(range(0, n_flashes, 6))        # Target -> target
    assert epochs.X.shape[1:] == (3, paradigm.n_times)                   # 256 -> 200 Hz


@pytest.mark.skipif(importlib.util.find_spec("moabb") is not None, reason="moabb installed")
def test_bnci2014_009_without_moabb_says_how_to_install(compose_train):
    cfg = compose_train(["experiment=p300_pca_cnn", "data=bnci2014_009"])
    with pytest.raises(Exception, match="MoabbRecordings needs MOABB: pip install moabb"):
        instantiate(cfg.data.source)


# --- plain files: sub-XX/sub-XX_run-R_eeg.edf with Target / NonTarget annotations ---

def _write_p300_files(root: Path, n_subjects: int, n_runs: int) -> dict[tuple[int, int], int]:
    """Synthetic oddball sessions at 256 Hz exported as EDF in the description's layout;
    returns the number of Target annotations per (subject, run)."""
    targets = {}
    for subject in range(1, n_subjects + 1):
        gen = SyntheticP300(n_subjects=subject, n_sessions=n_runs, trials_per_session=6,
                            snr=3.0, sfreq=256.0, seed=5)
        for run, raw in enumerate(gen.load(subject), start=1):
            ann = raw.annotations
            raw.set_annotations(mne.Annotations(ann.onset, ann.duration,
                                                [CODES.get(d, d) for d in ann.description]))
            path = root / f"sub-{subject:02d}" / f"sub-{subject:02d}_run-{run}_eeg.edf"
            path.parent.mkdir(parents=True, exist_ok=True)
            mne.export.export_raw(path, raw, fmt="edf", overwrite=True, verbose="error")
            targets[subject, run] = int((raw.annotations.description == "Target").sum())
    return targets


@pytest.fixture(scope="module")
def p300_root(tmp_path_factory) -> tuple[Path, dict]:
    root = tmp_path_factory.mktemp("p300_files")
    return root, _write_p300_files(root, n_subjects=2, n_runs=2)


def test_p300_files_description_reads_the_layout(p300_root, compose_train):
    root, targets = p300_root
    cfg = compose_train(["experiment=p300_pca_cnn", "data=p300_files", f"data.root={root}",
                         "data.source.n_subjects=2", "data.source.runs=[1,2]"])
    source = instantiate(cfg.data.source)
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    assert source.subjects == [1, 2]
    epochs = load_subject_epochs(source, 2, paradigm)
    for run in (1, 2):            # Target -> target; 1 target in 5 flashes
        in_run = epochs.session == run
        assert int(epochs.y[in_run].sum()) == targets[2, run]
        assert int(in_run.sum()) == 5 * targets[2, run]
    assert epochs.X.shape[1:] == (3, paradigm.n_times) and epochs.sfreq == 200.0


def test_p300_files_description_needs_its_subject_count(p300_root, compose_train):
    cfg = compose_train(["experiment=p300_pca_cnn", "data=p300_files",
                         f"data.root={p300_root[0]}"])
    with pytest.raises(Exception, match="n_subjects"):
        instantiate(cfg.data.source)


@pytest.mark.slow
def test_p300_files_train_one_epoch_through_train_py(p300_root, tmp_path):
    root, _ = p300_root
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "experiment=p300_pca_cnn", "data=p300_files",
         f"data.root={root}", "data.source.n_subjects=2", "data.source.runs=[1,2]", "runs=1",
         "trainer.max_epochs=1", "num_threads=1", f"hydra.run.dir={out}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (out / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["subject"]) for r in rows] == [1, 2]
    assert all(r["held_out"] == "1" and int(r["n_test"]) > 0 for r in rows)
    assert all(0.0 <= float(r["auc"]) <= 1.0 and 0.0 <= float(r["ba"]) <= 1.0 for r in rows)
    text = (out / "results.md").read_text()
    assert "p300_files" in text and "| AUC |" in text and "| BA |" in text
