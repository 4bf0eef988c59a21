"""train.py end to end: fast_dev_run of every experiment, a run that must learn, the
checkpoint it leaves, and multirun sweeps."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra.utils import instantiate

from eegnets.decoder import EEGDecoder
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.metrics import classifier_scores
from eegnets.training import run_experiment

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["runs=1", "data.subjects=[1]", "data.source.n_sessions=2",
         "data.source.trials_per_session=12"]


def _train(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


FAST_DEV_EXPERIMENTS = ["mi_csp_cnn", "p300_pca_cnn", "mi_cnn", "p300_cnn"]


@pytest.fixture(scope="module")
def fast_dev_runs(tmp_path_factory) -> dict[str, tuple[int, str, str, Path]]:
    """``train.py experiment=E trainer.fast_dev_run=true`` of every experiment, the runs side
    by side (mostly start-up, which the two cores share): E -> (return code, stdout, stderr,
    run folder)."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    started = {}
    for experiment in FAST_DEV_EXPERIMENTS:
        cwd = tmp_path_factory.mktemp(experiment)
        out = cwd / "run"
        started[experiment] = out, subprocess.Popen(
            [sys.executable, str(ROOT / "train.py"), f"experiment={experiment}",
             "trainer.fast_dev_run=true", *SMALL, f"hydra.run.dir={out}"], cwd=cwd, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = {}
    for experiment, (out, proc) in started.items():
        stdout, stderr = proc.communicate(timeout=600)
        runs[experiment] = proc.returncode, stdout, stderr, out
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("experiment", FAST_DEV_EXPERIMENTS)
def test_fast_dev_run_writes_every_output(experiment, fast_dev_runs):
    returncode, stdout, stderr, out = fast_dev_runs[experiment]
    assert returncode == 0, stderr[-3000:]
    for name in ("config_resolved.yaml", "metrics.csv", "subjects.csv", "results.md",
                 "confusion_matrix.png", "confusion_matrix.csv"):
        assert (out / name).is_file(), name
    assert "| CA(%) |" in stdout and "Thesis" in stdout
    assert f"experiment_name: {experiment}" in (out / "config_resolved.yaml").read_text()
    rows = _rows(out / "metrics.csv")
    assert len(rows) == 1 and rows[0]["seed"] == str(1000 * 1 + 0)


@pytest.mark.slow
def test_multirun_sweeps_seeds(tmp_path):
    sweep = tmp_path / "sweep"
    proc = _train(["-m", "seed=0,7", "trainer.fast_dev_run=true", *SMALL,
                   f"hydra.sweep.dir={sweep}"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    seeds = sorted(int(_rows(sweep / job / "metrics.csv")[0]["seed"]) for job in ("0", "1"))
    assert seeds == [1000, 1007]


@pytest.mark.slow
def test_mi_decoder_learns_and_its_checkpoint_reproduces(compose_train, tmp_path):
    """Separable synthetic MI (deep ERD): accuracy far above the 33 % chance level, and the
    saved best checkpoint alone gives the same test predictions."""
    cfg = compose_train(["runs=1", "data.subjects=[1]", "data.source.erd_depth=0.9",
                         "data.source.snr=2.0", "trainer.max_epochs=25"])
    result = run_experiment(cfg, tmp_path)
    row = result.rows[0]
    assert row["ca"] > 70.0 and row["kappa"] > 0.5
    assert 0 < row["ct_s"] < 1.0

    decoder = EEGDecoder.load_from_checkpoint(row["checkpoint"], map_location="cpu")
    assert decoder.hparams.paradigm["band"]["l_freq"] == 8.0
    epochs = load_subject_epochs(instantiate(cfg.data.source), 1,
                                 Paradigm.from_config(cfg.data.paradigm))
    test = epochs.session == row["held_out"]
    pred = decoder.decide(decoder.predict_proba(epochs.X[test])).numpy()
    again = classifier_scores(epochs.y[test], pred, 3)
    assert again.ca == pytest.approx(row["ca"])
    assert result.confusion.sum() == row["n_test"]


@pytest.mark.slow
def test_p300_decoder_learns(compose_train, tmp_path):
    cfg = compose_train(["experiment=p300_pca_cnn", "runs=1", "data.subjects=[1]",
                         "data.source.snr=3.0", "data.source.n_sessions=3"])
    row = run_experiment(cfg, tmp_path).rows[0]
    # always answering "non-target" would give CA 80 % but TPR 0 and kappa 0
    assert row["tpr"] > 0.6 and row["fpr"] < 0.25 and row["kappa"] > 0.4

