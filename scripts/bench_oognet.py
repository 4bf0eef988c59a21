"""Benchmark of OOGNet on this machine: inference latency against Faster R-CNN, training step.

    python scripts/bench_oognet.py --out bench/oognet            # CPU, 2 threads
    python scripts/bench_oognet.py --device cuda --out bench/gpu
    python scripts/bench_oognet.py --quick --out /tmp/bench       # smoke run, seconds-minutes
    python scripts/bench_oognet.py --out bench/oognet --sizes 224 480x640
    python scripts/bench_oognet.py --out bench/oognet --sizes 224 480x640 --eager \
        --models oognet_resnet101 fasterrcnn_resnet50_fpn --no-train --profile --steps
    python scripts/bench_oognet.py --out bench/oognet --sizes 224 480x640 --bf16 --no-train \
        --models oognet_resnet101 fasterrcnn_resnet50_fpn \
        --mapg outputs/oognet_cpu/run/oognet.pt --dataset data/grasp_sim_det

Models and method: :mod:`oognet.evaluation.latency` (random weights, batch 1, detections
capped at ``--detections``, OOGNet through its fast inference path and with ``--eager`` its
eager model beside it, every model of a frame size timed side by side; at a frame other than
224 px Faster R-CNN too runs at that frame, not resized to its default 800 px; one SGD step of
the end-to-end stage on ``--batch`` synthetic images, each OOGNet configuration in its own
process for its own peak memory). The thesis reports 0.1 s per frame for OOGNet (11 fps,
4.7.4, Table 4.4) on its GPU. ``--profile`` first splits one OOGNet ResNet-101 call (eager
and fast path, every frame size) into its parts with ``torch.profiler`` and writes
``oognet_profile.md``; ``--steps`` times OOGNet ResNet-101 with each change of the fast
path added in turn (``oognet_fast_path_steps.md``); ``--cost`` counts each model's FLOPs and
memory traffic per frame and the roofline bound they set on an H100 and on the thesis' GTX
1080 Ti (:mod:`bcirun.cost`, an estimate for when no GPU is lent; ``oognet_cost.md`` and
``cost_<model>_<frame>: <GFLOP> GFLOP <GB> GB`` lines). Prints a Markdown table, then one line
per timed frame size and model, ``oognet_r101_224: <ms> ms``, ``frcnn_r50_fpn_224: <ms> ms``
and ``ratio_224: <x>`` (OOGNet's median over Faster R-CNN's; with ``--eager``,
``oognet_r101_eager_224`` and ``ratio_eager_224`` before them; with ``--bf16``, the fast path
in bfloat16 timed beside, ``oognet_r101_bf16_224`` and ``ratio_bf16_224`` after them). ``--mapg
CHECKPOINT --dataset DIR`` scores a trained checkpoint on its test split through the eager
model and both fast paths (:mod:`oognet.evaluation.fast_path_scores`; ``oognet_fast_path_mapg.md``
and ``mapg_<path>: <%>`` lines), which says whether bfloat16 costs accuracy.
``--onnxruntime`` times each heavy part of the float32 fast path in torch and in ONNX Runtime
side by side (:mod:`oognet.evaluation.engine_parts`; ``oognet_onnxruntime_parts.md`` and
``onnxruntime_parts_<frame>: <x>`` lines, torch's time over ONNX Runtime's), and the whole
fast path with ONNX Runtime as its engine beside the others (``oognet_r101_ort_224`` and
``ratio_ort_224`` lines); ``--inductor`` times each heavy part in torch and compiled by
``torch.compile`` with freezing (``oognet_inductor_parts.md``, ``inductor_parts_<frame>: <x>``
lines). It writes
``bench_oognet.csv``, ``bench_oognet.md`` and ``run.json`` (the run record, with the rows)
into ``--out``. A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import torch

from bcirun.cli import RunOutputs, script_parser, write_outputs
from oognet.evaluation.engine_parts import COMPARED_ENGINES, engine_report
from oognet.evaluation.fast_path_scores import fast_path_mapg, mapg_report
from oognet.evaluation.latency import (
    MODELS,
    BenchSettings,
    bench,
    bench_fast_path_steps,
    cost_report,
    markdown,
    profile_table,
    steps_markdown,
    summary_lines,
)

ROOT = Path(__file__).resolve().parents[1]
SWITCHES = {  # --flag: help
    "--eager": "also time each OOGNet's eager model beside its fast inference path",
    "--no-train": "skip the training-step rows",
    "--profile": "profile OOGNet ResNet-101's parts first (oognet_profile.md)",
    "--steps": "time OOGNet ResNet-101 with each fast-path change added in turn "
               "(oognet_fast_path_steps.md)",
    "--cost": "count FLOPs and memory traffic per frame, with the GPU roofline bounds "
              "(oognet_cost.md)",
    "--bf16": "also time OOGNet's fast path in bfloat16",
    "--onnxruntime": "time the fast path's heavy parts in torch and in ONNX Runtime "
                     "(oognet_onnxruntime_parts.md), and the fast path on ONNX Runtime beside "
                     "the others (needs the onnx extra)",
    "--inductor": "time the fast path's heavy parts in torch and compiled by torch.compile "
                  "with freezing (oognet_inductor_parts.md)",
    "--quick": "smoke run: 3 timed calls, 1 warm-up, batch 1 (overrides the three)",
}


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
    for flag, text in SWITCHES.items():
        ap.add_argument(flag, action="store_true", help=text)
    ap.add_argument("--mapg", metavar="CHECKPOINT",
                    help="score this oognet.pt on --dataset's test split through the eager "
                         "model and both fast paths (oognet_fast_path_mapg.md)")
    ap.add_argument("--dataset", help="the grasp dataset folder of --mapg")
    ap.add_argument("--split-seed", type=int, default=0,
                    help="the seed of --mapg's 4:1 split (the training run's seed)")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.warmup, args.batch = min(args.runs, 3), 1, 1
    if args.device == "cuda" and not torch.cuda.is_available():
        ap.error("--device cuda but torch sees no CUDA device")
    for engine in COMPARED_ENGINES:
        if getattr(args, engine) and args.device != "cpu":
            ap.error(f"--{engine} compares the engines on the CPU: leave out --device cuda")
    if bool(args.mapg) != bool(args.dataset):
        ap.error("--mapg and --dataset go together")
    settings = BenchSettings(args.device, args.threads, args.runs, args.warmup, args.batch,
                             args.detections, args.eager, args.bf16, args.onnxruntime)
    torch.set_num_threads(settings.threads)
    reports: dict[str, tuple[str, list[str]]] = {}  # file -> (Markdown, summary lines)

    def report(name: str, text: str, lines: list[str] | None = None) -> None:
        reports[name] = text, lines or []
        print(text)

    if args.mapg:
        report("oognet_fast_path_mapg.md",
               *mapg_report(fast_path_mapg(args.mapg, args.dataset, args.split_seed)))
    if args.profile:
        report("oognet_profile.md", profile_table(args.sizes, settings))
    if args.steps:
        report("oognet_fast_path_steps.md", steps_markdown(
            [row for size in args.sizes for row in bench_fast_path_steps(settings, size)]))
    if args.cost:
        report("oognet_cost.md", *cost_report(args.models, settings.detections, args.sizes))
    for engine in COMPARED_ENGINES:
        if getattr(args, engine):
            report(f"oognet_{engine}_parts.md", *engine_report(engine, args.sizes, settings))
    rows = bench(args.models, settings, args.sizes, train=not args.no_train)
    texts = {name: text for name, (text, _) in reports.items()}
    texts["bench_oognet.md"] = table = markdown(rows)
    write_outputs(args.out, RunOutputs(
        {"bench_oognet.csv": rows}, texts, table.rstrip("\n"),
        {"settings": asdict(settings), "torch": torch.__version__, "rows": rows}), args)
    print("\n".join([*(line for _, lines in reports.values() for line in lines),
                     *summary_lines(rows)]))


if __name__ == "__main__":
    main()
