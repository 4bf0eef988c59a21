"""Benchmark of an EEG decoder on this machine: per-subject training time, and single-trial
and batched inference latency of the trained decoder (projection + CNN + softmax).

    python scripts/bench_eeg.py                      # mi_csp_cnn, subject 1
    python scripts/bench_eeg.py --experiment p300_pca_cnn --trials 500

Ends with three machine-readable lines: ``single-trial: <ms> ms``, ``batched: <ms> ms per
trial`` and ``train: <s> s per subject``. Goals (issue 2): single-trial under 5 ms on 2 CPU
cores (the thesis reports 0.576 s for MI and 0.151 s for P300 per trial, Table 4.2) and
training under 60 s per subject. A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate

from eegnets.config import compose_run_config
from eegnets.decoder import EEGDecoder
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.training import run_experiment


def _latencies_ms(decoder: EEGDecoder, X: np.ndarray, batch: int) -> np.ndarray:
    x = torch.as_tensor(X, dtype=torch.float32)
    decoder.predict_proba(x[:batch])  # warm-up
    out = []
    for i in range(0, len(x) - batch + 1, batch):
        t0 = time.perf_counter()
        decoder.predict_proba(x[i:i + batch])
        out.append((time.perf_counter() - t0) * 1e3 / batch)
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiment", default="mi_csp_cnn")
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--trials", type=int, default=300, help="trials timed one at a time")
    ap.add_argument("--batch", type=int, default=64, help="batch size of the batched timing")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. num_threads=1")
    args = ap.parse_args()

    out = Path(tempfile.mkdtemp(prefix="bench_eeg_"))
    cfg = compose_run_config([f"experiment={args.experiment}", "runs=1",
                              f"data.subjects=[{args.subject}]", *args.overrides], out)
    torch.set_num_threads(cfg.num_threads)

    t0 = time.perf_counter()
    row = run_experiment(cfg, out).rows[0]
    train_s = time.perf_counter() - t0

    decoder = EEGDecoder.load_from_checkpoint(row["checkpoint"], map_location="cpu").eval()
    epochs = load_subject_epochs(instantiate(cfg.data.source), args.subject,
                                 Paradigm.from_config(cfg.data.paradigm))
    X = np.resize(epochs.X, (max(args.trials, args.batch * 4), *epochs.X.shape[1:]))
    single = _latencies_ms(decoder, X[:args.trials], 1)
    batched = _latencies_ms(decoder, X, args.batch)
    print(f"{args.experiment}: subject {args.subject}, CA {row['ca']:.1f} %, "
          f"{torch.get_num_threads()} torch threads, input {tuple(epochs.X.shape[1:])}")
    print(f"single-trial latency: median {np.median(single):.3f} ms, "
          f"p95 {np.percentile(single, 95):.3f} ms over {len(single)} trials")
    print(f"single-trial: {np.median(single):.3f} ms")
    print(f"batched: {np.median(batched):.4f} ms per trial")
    print(f"train: {train_s:.1f} s per subject")


if __name__ == "__main__":
    main()
