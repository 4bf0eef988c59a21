"""Benchmark of OOGNet on this machine: inference latency against Faster R-CNN, training step.

    python scripts/bench_oognet.py --out bench/oognet            # CPU, 2 threads
    python scripts/bench_oognet.py --device cuda --out bench/gpu
    python scripts/bench_oognet.py --quick --out /tmp/bench       # smoke run, seconds-minutes
    python scripts/bench_oognet.py --out bench/oognet --sizes 224 480x640

Models and method: :mod:`oognet.evaluation.latency` (random weights, batch 1, detections
capped at ``--detections``; one SGD step of the end-to-end stage on ``--batch`` synthetic
images, each OOGNet configuration in its own process for its own peak memory). The thesis
reports 0.1 s per frame for OOGNet (11 fps, 4.7.4, Table 4.4) on its GPU. Prints a Markdown
table, then one line per timed frame size and model, ``oognet_r101_224: <ms> ms``,
``frcnn_r50_fpn_224: <ms> ms`` and ``ratio_224: <x>`` (OOGNet's median over Faster R-CNN's),
and writes ``bench_oognet.csv``, ``bench_oognet.md`` and ``run.json`` (the run record, with
the rows) into ``--out``. A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import torch

from bcirun.cli import RunOutputs, script_parser, write_outputs
from oognet.evaluation.latency import MODELS, BenchSettings, bench, markdown, summary_lines

ROOT = Path(__file__).resolve().parents[1]


def frame_size(text: str) -> tuple[int, int]:
    """``"224"`` -> (224, 224); ``"480x640"`` -> (480, 640)."""
    h, _, w = text.partition("x")
    return int(h), int(w or h)


def main() -> None:
    ap = script_parser(__doc__, ROOT / "outputs" / "bench_oognet", seed=None)
    ap.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    ap.add_argument("--threads", type=int, default=2, help="torch threads (CPU)")
    ap.add_argument("--runs", type=int, default=20, help="timed calls per benchmark")
    ap.add_argument("--warmup", type=int, default=3, help="untimed calls first")
    ap.add_argument("--batch", type=int, default=2, help="images per training step")
    ap.add_argument("--detections", type=int, default=10, help="detections per image, at most")
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--sizes", nargs="+", type=frame_size, default=[(224, 224)],
                    metavar="HxW", help="inference frame sizes (default 224; e.g. 480x640)")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 3 timed calls, 1 warm-up, batch 1 (overrides the three)")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.warmup, args.batch = min(args.runs, 3), 1, 1
    if args.device == "cuda" and not torch.cuda.is_available():
        ap.error("--device cuda but torch sees no CUDA device")
    settings = BenchSettings(args.device, args.threads, args.runs, args.warmup, args.batch,
                             args.detections)
    rows = bench(args.models, settings, args.sizes)
    table = markdown(rows)
    write_outputs(args.out, RunOutputs(
        {"bench_oognet.csv": rows}, {"bench_oognet.md": table}, table.rstrip("\n"),
        {"settings": asdict(settings), "torch": torch.__version__, "rows": rows}), args)
    print("\n".join(summary_lines(rows)))


if __name__ == "__main__":
    main()
