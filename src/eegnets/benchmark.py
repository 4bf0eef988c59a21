"""Benchmark of an EEG decoder on this machine: training time of one subject, and the
single-trial and batched inference latency of the trained decoder (projection + CNN +
softmax), timed by :func:`bcirun.timing.time_calls`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate

from bcirun.cli import RunOutputs
from bcirun.config import compose_run_config
from bcirun.timing import Timing, time_calls
from eegnets.decoder import EEGDecoder
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.training import run_experiment


def batch_latency(decoder: EEGDecoder, X: np.ndarray, batch: int) -> Timing:
    """Times of ``decoder.predict_proba`` on consecutive batches of ``batch`` trials of
    ``X`` (a trailing incomplete batch is dropped), after one warm-up batch; divide by
    ``batch`` for the time per trial."""
    x = torch.as_tensor(X, dtype=torch.float32)
    chunks = [x[i:i + batch] for i in range(0, len(x) - batch + 1, batch)]
    return time_calls(decoder.predict_proba, chunks, warmup=1)


def benchmark_decoder(experiment: str, subject: int, trials: int, batch: int,
                      overrides: Sequence[str], out: Path) -> RunOutputs:
    """Train ``experiment`` on ``subject`` (one run) in ``out`` and time its decoder.

    Parameters
    ----------
    experiment : str
        A ``train.py`` experiment (``configs/experiment/NAME.yaml``).
    subject : int
        The subject trained and timed.
    trials : int
        Trials timed one at a time (the subject's trials, repeated as needed).
    batch : int
        Batch size of the batched timing (over at least four batches).
    overrides : sequence of str
        Extra Hydra overrides (``num_threads=1``, ``trainer.max_epochs=2``).
    out : Path
        The training run's folder.

    Returns
    -------
    RunOutputs
        ``bench_eeg.csv`` (one row), printed with the machine-readable lines
        ``single-trial: <ms> ms``, ``batched: <ms> ms per trial`` and
        ``train: <s> s per subject``.
    """
    cfg = compose_run_config([f"experiment={experiment}", "runs=1",
                              f"data.subjects=[{subject}]", *overrides], out)
    torch.set_num_threads(cfg.num_threads)

    t0 = time.perf_counter()
    row = run_experiment(cfg, out).rows[0]
    train_s = time.perf_counter() - t0

    decoder = EEGDecoder.load_from_checkpoint(row["checkpoint"], map_location="cpu").eval()
    epochs = load_subject_epochs(instantiate(cfg.data.source), subject,
                                 Paradigm.from_config(cfg.data.paradigm))
    X = np.resize(epochs.X, (max(trials, batch * 4), *epochs.X.shape[1:]))
    single = batch_latency(decoder, X[:trials], 1)
    batched = batch_latency(decoder, X, batch)
    result = {"experiment": experiment, "subject": subject, "ca": row["ca"],
              "input_shape": tuple(epochs.X.shape[1:]),
              **{f"single_{k}": v for k, v in single.row(3).items()},
              "batched_ms_per_trial": round(batched.median_ms / batch, 4), "batch": batch,
              "train_s": round(train_s, 1)}
    printed = (f"{experiment}: subject {subject}, CA {row['ca']:.1f} %, "
               f"{single.threads} torch threads, input {tuple(epochs.X.shape[1:])}\n"
               f"single-trial latency: median {single.median_ms:.3f} ms, "
               f"p90 {single.p90_ms:.3f} ms over {single.runs} trials\n"
               f"single-trial: {single.median_ms:.3f} ms\n"
               f"batched: {batched.median_ms / batch:.4f} ms per trial\n"
               f"train: {train_s:.1f} s per subject")
    return RunOutputs(tables={"bench_eeg.csv": [result]}, printed=printed)
