"""Benchmark of an EEG decoder on this machine: training time and inference latency.

    python scripts/bench_eeg.py                      # mi_csp_cnn, subject 1
    python scripts/bench_eeg.py --experiment p300_pca_cnn --trials 500
    python scripts/bench_eeg.py num_threads=1 trainer.max_epochs=2

The training run and the timings are ``eegnets.benchmark.benchmark_decoder``. Ends with
three machine-readable lines: ``single-trial: <ms> ms``, ``batched: <ms> ms per trial`` and
``train: <s> s per subject``. Goals: single-trial under 5 ms on 2 CPU cores (the thesis
reports 0.576 s for MI and 0.151 s for P300 per trial, Table 4.2) and training under 60 s
per subject. A benchmark, not a test: it asserts nothing. Writes the training run,
bench_eeg.csv and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from eegnets.benchmark import benchmark_decoder


def main() -> None:
    ap = script_parser(__doc__, "outputs/bench_eeg")
    ap.add_argument("--experiment", default="mi_csp_cnn")
    ap.add_argument("--subject", type=int, default=1)
    ap.add_argument("--trials", type=int, default=300, help="trials timed one at a time")
    ap.add_argument("--batch", type=int, default=64, help="batch size of the batched timing")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. num_threads=1")
    args = ap.parse_args()
    outputs = benchmark_decoder(args.experiment, args.subject, args.trials, args.batch,
                                [f"seed={args.seed}", *args.overrides], args.out)
    write_outputs(args.out, outputs, args)


if __name__ == "__main__":
    main()
