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
from bcirun.tables import markdown_table
from oognet.evaluation.engine_parts import compare_parts, parts_total
from oognet.evaluation.fast_path_scores import fast_path_mapg
from oognet.evaluation.latency import (
    MODELS,
    BenchSettings,
    bench,
    bench_fast_path_steps,
    build,
    cost_rows,
    frame,
    frame_name,
    inference_model,
    markdown,
    profile_inference,
    profile_markdown,
    steps_markdown,
    summary_lines,
)
from oognet.model.inference import optimise_for_inference

ROOT = Path(__file__).resolve().parents[1]


def frame_size(text: str) -> tuple[int, int]:
    """``"224"`` -> (224, 224); ``"480x640"`` -> (480, 640)."""
    h, _, w = text.partition("x")
    return int(h), int(w or h)


def profile_table(sizes: list[tuple[int, int]], settings: BenchSettings) -> str:
    """:func:`profile_inference` of OOGNet ResNet-101, eager and fast path, at every frame
    size (CPU, ``settings.threads`` threads, up to 3 profiled calls), as Markdown."""
    torch.set_num_threads(settings.threads)
    profiles = {}
    for size in sizes:
        eager = build("oognet_resnet101", settings.detections, size).eval()
        for path, model in (("eager", eager), ("fast", optimise_for_inference(eager))):
            profiles[f"{path}, {frame_name(size)}"] = profile_inference(
                model, size, min(settings.runs, 3))
    return profile_markdown(profiles)


def engine_table(engine: str, sizes: list[tuple[int, int]], settings: BenchSettings
                 ) -> tuple[str, list[str]]:
    """:func:`compare_parts` of OOGNet ResNet-101's float32 fast path in ``engine`` at every
    frame size, as Markdown, and one ``<engine>_parts_<frame>: <x>`` line per frame."""
    rows, lines = [], []
    for size in sizes:
        rgb, depth = frame(0, size)
        parts = compare_parts(inference_model("oognet_resnet101", settings.detections, size),
                              rgb, depth, engine=engine, runs=settings.runs,
                              warmup=settings.warmup, threads=settings.threads)
        total = parts_total(parts)
        rows += [{"frame": frame_name(size), **r} for r in (*parts, total)]
        lines.append(f"{engine}_parts_{frame_name(size)}: {total['speedup']}x")
    return markdown_table(list(rows[0]), [list(r.values()) for r in rows]) + "\n", lines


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
    ap.add_argument("--eager", action="store_true",
                    help="also time each OOGNet's eager model beside its fast inference path")
    ap.add_argument("--no-train", action="store_true", help="skip the training-step rows")
    ap.add_argument("--profile", action="store_true",
                    help="profile OOGNet ResNet-101's parts first (oognet_profile.md)")
    ap.add_argument("--steps", action="store_true",
                    help="time OOGNet ResNet-101 with each fast-path change added in turn "
                         "(oognet_fast_path_steps.md)")
    ap.add_argument("--cost", action="store_true",
                    help="count FLOPs and memory traffic per frame, with the GPU roofline "
                         "bounds (oognet_cost.md)")
    ap.add_argument("--bf16", action="store_true",
                    help="also time OOGNet's fast path in bfloat16")
    ap.add_argument("--mapg", metavar="CHECKPOINT",
                    help="score this oognet.pt on --dataset's test split through the eager "
                         "model and both fast paths (oognet_fast_path_mapg.md)")
    ap.add_argument("--onnxruntime", action="store_true",
                    help="time the fast path's heavy parts in torch and in ONNX Runtime "
                         "(oognet_onnxruntime_parts.md), and the fast path on ONNX Runtime "
                         "beside the others (needs the onnx extra)")
    ap.add_argument("--inductor", action="store_true",
                    help="time the fast path's heavy parts in torch and compiled by "
                         "torch.compile with freezing (oognet_inductor_parts.md)")
    ap.add_argument("--dataset", help="the grasp dataset folder of --mapg")
    ap.add_argument("--split-seed", type=int, default=0,
                    help="the seed of --mapg's 4:1 split (the training run's seed)")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 3 timed calls, 1 warm-up, batch 1 (overrides the three)")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.warmup, args.batch = min(args.runs, 3), 1, 1
    if args.device == "cuda" and not torch.cuda.is_available():
        ap.error("--device cuda but torch sees no CUDA device")
    for flag in ("onnxruntime", "inductor"):
        if getattr(args, flag) and args.device != "cpu":
            ap.error(f"--{flag} compares the engines on the CPU: leave out --device cuda")
    if bool(args.mapg) != bool(args.dataset):
        ap.error("--mapg and --dataset go together")
    settings = BenchSettings(args.device, args.threads, args.runs, args.warmup, args.batch,
                             args.detections, args.eager, args.bf16, args.onnxruntime)
    texts = {}
    mapg_lines = []
    if args.mapg:
        torch.set_num_threads(settings.threads)
        scores = fast_path_mapg(args.mapg, args.dataset, args.split_seed)
        texts["oognet_fast_path_mapg.md"] = markdown_table(
            ["path", "mAPg (%)", "test images"],
            [[r["path"], r["mapg_pct"], r["test_images"]] for r in scores]) + "\n"
        print(texts["oognet_fast_path_mapg.md"])
        mapg_lines = [f"mapg_{r['key']}: {r['mapg_pct']} %" for r in scores]
    if args.profile:
        texts["oognet_profile.md"] = profile_table(args.sizes, settings)
        print(texts["oognet_profile.md"])
    if args.steps:
        torch.set_num_threads(settings.threads)
        steps = [row for size in args.sizes for row in bench_fast_path_steps(settings, size)]
        texts["oognet_fast_path_steps.md"] = steps_markdown(steps)
        print(texts["oognet_fast_path_steps.md"])
    cost_lines = []
    if args.cost:
        torch.set_num_threads(settings.threads)
        costs = cost_rows(args.models, settings.detections, args.sizes)
        texts["oognet_cost.md"] = markdown_table(list(costs[0]), [list(r.values())
                                                                  for r in costs]) + "\n"
        print(texts["oognet_cost.md"])
        cost_lines = [f"cost_{r['model']}_{r['frame']}: {r['gflop']} GFLOP {r['gb_moved']} GB"
                      for r in costs]
    engine_lines = []
    for engine in ("onnxruntime", "inductor"):
        if getattr(args, engine):
            name = f"oognet_{engine}_parts.md"
            texts[name], lines = engine_table(engine, args.sizes, settings)
            print(texts[name])
            engine_lines += lines
    rows = bench(args.models, settings, args.sizes, train=not args.no_train)
    texts["bench_oognet.md"] = table = markdown(rows)
    write_outputs(args.out, RunOutputs(
        {"bench_oognet.csv": rows}, texts, table.rstrip("\n"),
        {"settings": asdict(settings), "torch": torch.__version__, "rows": rows}), args)
    print("\n".join([*mapg_lines, *cost_lines, *engine_lines, *summary_lines(rows)]))


if __name__ == "__main__":
    main()
