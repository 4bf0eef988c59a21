"""OOGNet against torchvision's Faster R-CNN on this machine: inference latency of one frame,
where OOGNet's inference time goes, and the time and peak memory of one end-to-end training
step.

Models, all with random weights: OOGNet's thesis configuration (two-stream ResNet-101, 224 px
network input, frozen batch norm as with ImageNet weights), its CPU profile (ResNet-18, 128 px
network input, batch norm), and ``fasterrcnn_resnet50_fpn(weights=None,
weights_backbone=None)`` at ``min_size = max_size = 224``. Inference: eval mode under
``torch.inference_mode``, batch 1, one 224 x 224 RGB-D frame (or, for another frame size,
every model resized to that frame itself: ``min_size``, ``max_size`` = its shorter and longer
side), OOGNet through its fast inference path (:func:`oognet.model.inference.
optimise_for_inference`; with ``eager`` also the eager model, ``<name>_eager``; with ``bf16``
also the fast path in bfloat16, ``<name>_bf16``; with ``ort`` also the fast path with ONNX
Runtime as the engine of its heavy parts, ``<name>_ort``). The models
of one frame size are timed side by side (:func:`bcirun.timing.time_side_by_side`: median
and 90th percentile over the timed calls after the warm-up), so their ratio does not follow
the machine's load. Random weights score every class alike, so every model would return its
full 100 detections and OOGNet's grasp branch (a ResNet deep end per detection, 4.4.2) would
dominate; detections are capped per image (a scene has 3-5 objects, 4.6.1) and the count is
reported. :func:`profile_inference` splits one OOGNet call into its parts (the
``oognet.*`` ``record_function`` scopes of :meth:`oognet.model.OOGNet.detect`).
Training: one SGD step of the end-to-end stage (RPN + eq. 4.8 losses, backward, update) on a
fixed synthetic batch with 3 objects per image, each OOGNet configuration in its own process
so that the peak memory is its own: CPU the peak resident set size (``resource.getrusage``),
CUDA ``torch.cuda.max_memory_allocated``.
"""

from __future__ import annotations

import multiprocessing
import resource
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import torch
from torch import Tensor, nn
from torchvision.models.detection import fasterrcnn_resnet50_fpn

from bcirun.cost import DEVICES, measure_cost
from bcirun.tables import markdown_table
from bcirun.timing import time_calls, time_side_by_side
from oognet.model import OOGNet, oognet
from oognet.model.inference import optimise_for_inference

SIZE = 224  # px, the thesis' square frame
N_CLASSES = 17  # the rendered dataset's classes (4.6.1)
OOGNET_CONFIGS = {  # name -> oognet() arguments (random weights, as each profile trains)
    "oognet_resnet101": {"backbone": "resnet101", "norm": "frozen_bn"},
    "oognet_resnet18": {"backbone": "resnet18", "norm": "bn"},
}
MODELS = (*OOGNET_CONFIGS, "fasterrcnn_resnet50_fpn")
EAGER = "_eager"  # suffix of an OOGNet timed through its eager model
BF16 = "_bf16"  # suffix of an OOGNet timed through its fast path in bfloat16
ORT = "_ort"  # suffix of an OOGNet timed through its fast path on ONNX Runtime
VARIANTS = (EAGER, BF16, ORT)
# The machine-readable summary: model -> the name of its line
SUMMARY_NAMES = {"oognet_resnet101": "oognet_r101", "fasterrcnn_resnet50_fpn": "frcnn_r50_fpn",
                 **{f"oognet_resnet101{v}": f"oognet_r101{v}" for v in VARIANTS}}
# The fast inference path built up one change at a time, in order: step -> the
# optimise_for_inference options it turns on (batch-norm folding is on from the first step)
_STEP_OPTIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("+ batch norm folded", {}),
    ("+ reduction before ROI pooling", {"pool_reduced": True}),
    ("+ channels_last", {"channels_last": True}),
    ("+ ROI pooling on all threads", {"split_pooling": True}),
    ("+ FC layers through oneDNN", {"onednn_linear": True}),
    ("+ RoIAlign as two matrix products per ROI", {"separable_pooling": True}),
    ("+ bfloat16 (changes outputs by its rounding)", {"precision": "bfloat16"}),
)


def _cumulative_steps() -> dict[str, dict[str, Any] | None]:
    """:data:`_STEP_OPTIONS` as the options of each step's whole model: the switches of the
    steps so far on, the later boolean ones off (``None``: the eager model)."""
    later_off = {k: False for _, on in _STEP_OPTIONS for k, v in on.items() if v is True}
    steps: dict[str, dict[str, Any] | None] = {"eager": None}
    options: dict[str, Any] = dict(later_off)
    for step, on in _STEP_OPTIONS:
        options = {**options, **on}
        steps[step] = options
    return steps


# step -> optimise_for_inference options (None: the eager model)
FAST_PATH_STEPS = _cumulative_steps()
# The record_function scopes of one OOGNet inference call, in call order
PROFILE_PARTS = ("transform", "backbone", "rpn", "box_head", "box_nms", "grasp_branch",
                 "postprocess")


@dataclass(frozen=True)
class BenchSettings:
    """How the benchmark runs: device, torch threads, timed calls, untimed warm-up calls,
    images per training step, detections per image at most, whether OOGNet's eager model, its
    bfloat16 fast path and its fast path on ONNX Runtime are timed too."""

    device: str = "cpu"
    threads: int = 2
    runs: int = 20
    warmup: int = 3
    batch: int = 2
    detections: int = 10
    eager: bool = False  # also time OOGNet's eager model beside its fast inference path
    bf16: bool = False  # also time OOGNet's fast path in bfloat16
    ort: bool = False  # also time OOGNet's fast path with ONNX Runtime as its engine


def frame_name(size: tuple[int, int]) -> str:
    """``"224"`` for the square thesis frame, else ``"HxW"`` (e.g. ``"480x640"``)."""
    return str(size[0]) if size == (SIZE, SIZE) else f"{size[0]}x{size[1]}"


def build(name: str, detections: int, size: tuple[int, int] = (SIZE, SIZE)) -> nn.Module:
    """One of :data:`MODELS` with random weights (seeded), at most ``detections`` per image; at
    another frame ``size`` (h, w) than 224 x 224 every model resizes to the frame itself."""
    at_frame = {} if size == (SIZE, SIZE) else {"min_size": size[0], "max_size": max(size)}
    with torch.random.fork_rng():  # the same weights, proposals and detections in every run
        torch.manual_seed(0)
        if name in OOGNET_CONFIGS:
            return oognet(N_CLASSES, pretrained=False, **OOGNET_CONFIGS[name], **at_frame,
                          detections_per_image=detections)
        return fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None,
                                       num_classes=N_CLASSES + 1,
                                       box_detections_per_img=detections,
                                       **({"min_size": SIZE, "max_size": SIZE} | at_frame))


def frame(seed: int = 0, size: tuple[int, int] = (SIZE, SIZE)) -> tuple[Tensor, Tensor]:
    """A fixed RGB frame and its 3-channel depth, uint8 ``(3, h, w)``."""
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (3, *size), generator=g, dtype=torch.uint8)
    depth = torch.randint(0, 256, (1, *size), generator=g, dtype=torch.uint8)
    return rgb, depth.expand(3, -1, -1).contiguous()


def synthetic_batch(n: int, device: torch.device
                    ) -> tuple[list[Tensor], list[Tensor], list[dict[str, Tensor]]]:
    """``n`` 224 x 224 frames, each with 3 boxes of classes 1-3 and 2 grasps per box."""
    rgb, depth, targets = [], [], []
    for i in range(n):
        c, d = frame(i)
        boxes = torch.tensor([[20.0, 30.0, 90.0, 100.0], [110.0, 40.0, 200.0, 120.0],
                              [50.0, 130.0, 150.0, 210.0]]) + 4 * i
        centres = 0.5 * (boxes[:, :2] + boxes[:, 2:])
        grasps = torch.cat([torch.cat([centres + off, torch.tensor([[30.0, 10.0, 0.4]] * 3)],
                                      1) for off in (0.0, 5.0)])
        rgb.append(c.to(device))
        depth.append(d.to(device))
        targets.append({"boxes": boxes.to(device), "labels": torch.tensor([1, 2, 3], device=device),
                        "grasps": grasps.to(device),
                        "grasp_object": torch.tensor([0, 1, 2, 0, 1, 2], device=device)})
    return rgb, depth, targets


def network_input(model: nn.Module) -> int:
    """The shorter side (px) the model resizes a frame to."""
    return int(min(model.transform.min_size[0], model.transform.max_size))


def inference_model(name: str, detections: int, size: tuple[int, int] = (SIZE, SIZE),
                    ) -> nn.Module:
    """Model ``name`` (of :data:`MODELS`, an OOGNet's with :data:`EAGER` appended for its
    eager model, :data:`BF16` for its fast path in bfloat16 or :data:`ORT` for its fast path
    on ONNX Runtime) in eval mode, as it is timed: an OOGNet through its fast inference
    path."""
    variant = next((v for v in VARIANTS if name.endswith(v)), "")
    model = build(name.removesuffix(variant), detections, size).eval()
    if not isinstance(model, OOGNet) or variant == EAGER:
        return model
    return optimise_for_inference(model, precision="bfloat16" if variant == BF16 else "float32",
                                  engine="onnxruntime" if variant == ORT else "torch")


def bench_inference(names: Sequence[str], settings: BenchSettings,
                    size: tuple[int, int] = (SIZE, SIZE)) -> list[dict[str, Any]]:
    """Latency of one frame of ``size`` through each model of ``names``
    (:func:`inference_model`), timed side by side: one result row each."""
    device = torch.device(settings.device)
    models = {name: inference_model(name, settings.detections, size).to(device)
              for name in names}
    rgb, depth = (x.to(device) for x in frame(0, size))
    image = rgb.float() / 255
    last: dict[str, list[dict[str, Tensor]]] = {}

    def caller(name: str, model: nn.Module) -> Any:
        def call(_: None) -> None:
            last[name] = model([rgb], [depth]) if isinstance(model, OOGNet) else model([image])
        return call

    with torch.inference_mode():
        timings = time_side_by_side({n: caller(n, m) for n, m in models.items()},
                                    [None] * settings.runs, warmup=settings.warmup,
                                    device=device)
    return [{"benchmark": "inference", "model": name, "frame": frame_name(size),
             "network_input_px": network_input(models[name]), "device": settings.device,
             "batch": 1, **timings[name].row(), "detections": int(last[name][0]["boxes"].shape[0]),
             "peak_memory_mb": "", "memory": ""} for name in names]


def bench_fast_path_steps(settings: BenchSettings, size: tuple[int, int] = (SIZE, SIZE),
                          ) -> list[dict[str, Any]]:
    """OOGNet ResNet-101 on one frame of ``size`` with each change of its fast inference path
    added in turn (:data:`FAST_PATH_STEPS`), timed side by side: one row per step, with its
    speed-up over the eager model."""
    eager = build("oognet_resnet101", settings.detections, size).eval()
    models = {step: eager if options is None else optimise_for_inference(eager, **options)
              for step, options in FAST_PATH_STEPS.items()}
    rgb, depth = frame(0, size)
    with torch.inference_mode():
        timings = time_side_by_side({step: (lambda _, m=m: m([rgb], [depth]))
                                     for step, m in models.items()},
                                    [None] * settings.runs, warmup=settings.warmup)
    base = timings["eager"].median_ms
    return [{"benchmark": "fast_path_step", "model": "oognet_resnet101", "step": step,
             "frame": frame_name(size), **t.row(), "speed_up": round(base / t.median_ms, 2)}
            for step, t in timings.items()]


def steps_markdown(rows: list[dict[str, Any]]) -> str:
    """Rows of :func:`bench_fast_path_steps` as a Markdown table, with a trailing newline."""
    return markdown_table(["frame", "step", "median (ms)", "p90 (ms)", "speed-up"],
                          [[r["frame"], r["step"], r["median_ms"], r["p90_ms"],
                            f"{r['speed_up']:.2f}x"] for r in rows]) + "\n"


def profile_inference(model: OOGNet, size: tuple[int, int] = (SIZE, SIZE), runs: int = 3,
                      ) -> dict[str, Any]:
    """Where one OOGNet inference call's time goes: ``runs`` calls on :func:`frame` of
    ``size`` under ``torch.profiler`` (CPU), after one untimed call.

    Parameters
    ----------
    model : OOGNet
        In eval mode (eager or :func:`oognet.model.inference.optimise_for_inference`).
    size : (int, int)
        Frame height and width (px).
    runs : int
        Profiled calls.

    Returns
    -------
    dict
        ``parts``: per :data:`PROFILE_PARTS` scope and ``other`` (the call outside them) the
        CPU time in ms per call and its share; ``ops``: the 8 operators of most self CPU time,
        ms per call; ``proposals`` and ``detections`` per image; ``total_ms`` per call.
    """
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    rgb, depth = frame(0, size)
    proposals: list[int] = []
    hook = model.rpn.register_forward_hook(
        lambda _m, _i, out: proposals.append(int(out[0][0].shape[0])))
    try:
        with torch.inference_mode():
            model([rgb], [depth])
            with (torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU])
                  as prof, torch.profiler.record_function("oognet.call")):
                for _ in range(runs):
                    out = model([rgb], [depth])
    finally:
        hook.remove()
    events = {e.key: e for e in prof.key_averages()}
    total = events["oognet.call"].cpu_time_total / 1000 / runs
    parts = {p: events[f"oognet.{p}"].cpu_time_total / 1000 / runs if f"oognet.{p}" in events
             else 0.0 for p in PROFILE_PARTS}
    parts["other"] = max(0.0, total - sum(parts.values()))
    ops = sorted((e for e in prof.key_averages() if not e.key.startswith("oognet.")),
                 key=lambda e: e.self_cpu_time_total, reverse=True)[:8]
    return {"parts": [{"part": p, "ms": round(ms, 1), "share": round(ms / total, 3)}
                      for p, ms in parts.items()],
            "ops": [{"op": e.key, "ms": round(e.self_cpu_time_total / 1000 / runs, 1),
                     "calls": e.count // runs} for e in ops],
            "proposals": proposals[-1], "detections": int(out[0]["boxes"].shape[0]),
            "total_ms": round(total, 1)}


def bench_train_step(name: str, settings: BenchSettings) -> dict[str, Any]:
    """One configuration's training step (run in a fresh process: its own peak memory)."""
    torch.set_num_threads(settings.threads)
    device = torch.device(settings.device)
    torch.manual_seed(0)
    model = build(name, settings.detections).to(device).train()
    optimizer = torch.optim.SGD([p for p in model.parameters() if p.requires_grad], lr=1e-4,
                                momentum=0.9)
    rgb, depth, targets = synthetic_batch(settings.batch, device)

    def step(_: None) -> None:
        losses = model(rgb, depth, targets)
        optimizer.zero_grad()
        sum(losses.values()).backward()
        optimizer.step()

    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    timing = time_calls(step, [None] * settings.runs, warmup=settings.warmup, device=device)
    if device.type == "cuda":
        peak, memory = torch.cuda.max_memory_allocated(device) / 2**20, "cuda max allocated"
    else:  # ru_maxrss is in KiB on Linux, bytes on macOS
        scale = 2**20 if sys.platform == "darwin" else 2**10
        peak, memory = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / scale, "peak RSS"
    return {"benchmark": "train_step", "model": name, "frame": frame_name((SIZE, SIZE)),
            "network_input_px": network_input(model), "device": settings.device,
            "batch": settings.batch, **timing.row(), "detections": "",
            "peak_memory_mb": round(peak, 1), "memory": memory}


def bench(models: Sequence[str], settings: BenchSettings,
          sizes: Sequence[tuple[int, int]] = ((SIZE, SIZE),), train: bool = True,
          ) -> list[dict[str, Any]]:
    """Inference rows of every model at every frame size, then (``train``) the training-step
    rows of the OOGNet configurations among ``models`` (224 x 224, one fresh process each).

    Parameters
    ----------
    models : sequence of str
        Names of :data:`MODELS`.
    settings : BenchSettings
        Device, threads, timed and warm-up calls, batch and detections.
    sizes : sequence of (int, int)
        Frame sizes (h, w) of the inference rows.
    train : bool
        Add the training-step rows.

    Returns
    -------
    list of dict
        One row per benchmark, times in milliseconds (:meth:`bcirun.timing.Timing.row`).
    """
    torch.set_num_threads(settings.threads)
    variants = [suffix for suffix, on in ((EAGER, settings.eager), (BF16, settings.bf16),
                                          (ORT, settings.ort)) if on]
    timed = [*models, *(f"{m}{v}" for v in variants for m in models if m in OOGNET_CONFIGS)]
    rows = [row for size in sizes for row in bench_inference(timed, settings, size)]
    train_names = [name for name in models if train and name in OOGNET_CONFIGS]
    if not train_names:
        return rows
    with multiprocessing.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        rows += pool.starmap(bench_train_step, [(name, settings) for name in train_names])
    return rows


def cost_rows(models: Sequence[str], detections: int,
              sizes: Sequence[tuple[int, int]] = ((SIZE, SIZE),)) -> list[dict[str, Any]]:
    """FLOPs and memory traffic of one float32 frame through each model as it is timed
    (:func:`inference_model`), and the roofline bound on each of :data:`bcirun.cost.DEVICES`
    (:mod:`bcirun.cost`: an estimate, not a measurement; traffic halved on a bf16 device).

    Returns
    -------
    list of dict
        One row per model and frame: ``gflop``, ``gb_moved``, ``operators`` and, per device,
        ``<device> bound (ms)`` and ``<device> fps at most``, then ``eager host (ms)``, the
        host overhead of launching every operator (:meth:`bcirun.cost.Cost.host_ms`).
    """
    rows = []
    for size in sizes:
        rgb, depth = frame(0, size)
        for name in models:
            model = inference_model(name, detections, size)
            inputs = ([rgb], [depth]) if isinstance(model, OOGNet) else ([rgb.float() / 255],)
            cost = measure_cost(partial(model, *inputs))
            row: dict[str, Any] = {"model": name, "frame": frame_name(size),
                                   "gflop": round(cost.flops / 1e9, 1),
                                   "gb_moved": round(cost.bytes_moved / 1e9, 2),
                                   "operators": cost.operators}
            for d in DEVICES:
                ms = cost.bound_ms(d, d.traffic_scale)
                row[f"{d.name} {d.precision} bound (ms)"] = round(ms, 3)
                row[f"{d.name} {d.precision} fps at most"] = round(1e3 / ms)
            row["eager host (ms)"] = round(cost.host_ms(), 1)
            rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table, with a trailing newline; a frame column when frames other
    than 224 x 224 were timed."""
    frames = any(r["frame"] != frame_name((SIZE, SIZE)) for r in rows)
    return markdown_table(
        ["benchmark", "model", *(["frame"] if frames else []), "input (px)", "batch",
         "median (ms)", "p90 (ms)", "detections", "peak memory (MiB)"],
        [[r["benchmark"], r["model"], *([r["frame"]] if frames else []), r["network_input_px"],
          r["batch"], r["median_ms"], r["p90_ms"], r["detections"],
          f"{r['peak_memory_mb']} {r['memory']}"] for r in rows]) + "\n"


def summary_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Machine-readable lines per frame size: ``oognet_r101_<frame>: <ms> ms``,
    ``frcnn_r50_fpn_<frame>: <ms> ms`` (median inference latency) and ``ratio_<frame>: <x>``
    (OOGNet's median over Faster R-CNN's), for the models that were timed; where OOGNet's
    eager model was timed too, its ``oognet_r101_eager_<frame>`` and ``ratio_eager_<frame>``
    lines come first, for every frame; where its bfloat16 fast path or its fast path on ONNX
    Runtime was timed, ``oognet_r101_bf16_<frame>`` and ``ratio_bf16_<frame>`` (or ``_ort``)
    follow each frame's lines."""
    eager, lines = [], []
    for size in dict.fromkeys(r["frame"] for r in rows if r["benchmark"] == "inference"):
        medians = {r["model"]: r["median_ms"] for r in rows
                   if r["benchmark"] == "inference" and r["frame"] == size}
        named = {SUMMARY_NAMES[m]: ms for m, ms in medians.items() if m in SUMMARY_NAMES}
        base = named.get("frcnn_r50_fpn")
        variants = {v: named.pop(f"oognet_r101{v}", None) for v in VARIANTS}
        lines += [f"{n}_{size}: {ms} ms" for n, ms in named.items()]
        if len(named) == 2:
            lines.append(f"ratio_{size}: {named['oognet_r101'] / named['frcnn_r50_fpn']:.2f}")
        for v, ms in variants.items():
            if ms is None:
                continue
            out = eager if v == EAGER else lines
            out.append(f"oognet_r101{v}_{size}: {ms} ms")
            if base is not None:
                out.append(f"ratio{v}_{size}: {ms / base:.2f}")
    return eager + lines


def profile_markdown(profiles: dict[str, dict[str, Any]]) -> str:
    """Profiles of :func:`profile_inference` by name (e.g. ``"eager, 224"``) as Markdown: the
    parts of every profile side by side, then each profile's top operators."""
    names = list(profiles)
    first = profiles[names[0]]["parts"]
    table = markdown_table(
        ["part", *(f"{n} (ms)" for n in names), *(f"{n} (share)" for n in names)],
        [[row["part"], *(profiles[n]["parts"][i]["ms"] for n in names),
          *(f"{100 * profiles[n]['parts'][i]['share']:.0f} %" for n in names)]
         for i, row in enumerate(first)]
        + [["total", *(profiles[n]["total_ms"] for n in names), *("100 %" for _ in names)],
           ["proposals / detections",
            *(f"{profiles[n]['proposals']} / {profiles[n]['detections']}" for n in names),
            *("" for _ in names)]])
    ops = [f"\n{n}: operators of most self CPU time\n\n" + markdown_table(
        ["operator", "ms per call", "calls per call"],
        [[o["op"], o["ms"], o["calls"]] for o in p["ops"]]) for n, p in profiles.items()]
    return table + "\n" + "\n".join(ops) + "\n"


def profile_table(sizes: Sequence[tuple[int, int]], settings: BenchSettings) -> str:
    """:func:`profile_inference` of OOGNet ResNet-101, eager and fast path, at every frame
    size (up to 3 profiled calls), as Markdown."""
    profiles = {}
    for size in sizes:
        eager = build("oognet_resnet101", settings.detections, size).eval()
        for path, model in (("eager", eager), ("fast", optimise_for_inference(eager))):
            profiles[f"{path}, {frame_name(size)}"] = profile_inference(
                model, size, min(settings.runs, 3))
    return profile_markdown(profiles)


def cost_report(models: Sequence[str], detections: int, sizes: Sequence[tuple[int, int]]
                ) -> tuple[str, list[str]]:
    """:func:`cost_rows` as Markdown, and one ``cost_<model>_<frame>: <GFLOP> GFLOP <GB> GB``
    line per row."""
    costs = cost_rows(models, detections, sizes)
    table = markdown_table(list(costs[0]), [list(r.values()) for r in costs]) + "\n"
    return table, [f"cost_{r['model']}_{r['frame']}: {r['gflop']} GFLOP {r['gb_moved']} GB"
                   for r in costs]
