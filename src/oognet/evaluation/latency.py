"""OOGNet against torchvision's Faster R-CNN on this machine: inference latency of one frame
and the time and peak memory of one end-to-end training step.

Models, all with random weights: OOGNet's thesis configuration (two-stream ResNet-101, 224 px
network input, frozen batch norm as with ImageNet weights), its CPU profile (ResNet-18, 128 px
network input, batch norm), and ``fasterrcnn_resnet50_fpn(weights=None,
weights_backbone=None)`` at ``min_size = max_size = 224``. Inference: eval mode, batch 1, one
224 x 224 RGB-D frame (or, for another frame size, every model at that size), timed by
:func:`bcirun.timing.time_calls` (median and 90th percentile over the timed calls after the
warm-up). Random weights score every class alike, so every model would return its full 100
detections and OOGNet's grasp branch (a ResNet deep end per detection, 4.4.2) would dominate;
detections are capped per image (a scene has 3-5 objects, 4.6.1) and the count is reported.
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
from typing import Any

import torch
from torch import Tensor, nn
from torchvision.models.detection import fasterrcnn_resnet50_fpn

from bcirun.tables import markdown_table
from bcirun.timing import time_calls
from oognet.model import oognet

SIZE = 224  # px, the thesis' square frame
N_CLASSES = 17  # the rendered dataset's classes (4.6.1)
OOGNET_CONFIGS = {  # name -> oognet() arguments (random weights, as each profile trains)
    "oognet_resnet101": {"backbone": "resnet101", "norm": "frozen_bn"},
    "oognet_resnet18": {"backbone": "resnet18", "norm": "bn"},
}
MODELS = (*OOGNET_CONFIGS, "fasterrcnn_resnet50_fpn")
# The machine-readable summary: model -> the name of its line
SUMMARY_NAMES = {"oognet_resnet101": "oognet_r101", "fasterrcnn_resnet50_fpn": "frcnn_r50_fpn"}


@dataclass(frozen=True)
class BenchSettings:
    """How the benchmark runs: device, torch threads, timed calls, untimed warm-up calls,
    images per training step, detections per image at most."""

    device: str = "cpu"
    threads: int = 2
    runs: int = 20
    warmup: int = 3
    batch: int = 2
    detections: int = 10


def frame_name(size: tuple[int, int]) -> str:
    """``"224"`` for the square thesis frame, else ``"HxW"`` (e.g. ``"480x640"``)."""
    return str(size[0]) if size == (SIZE, SIZE) else f"{size[0]}x{size[1]}"


def build(name: str, detections: int, size: tuple[int, int] = (SIZE, SIZE)) -> nn.Module:
    """One of :data:`MODELS` with random weights, at most ``detections`` per image; at another
    frame ``size`` (h, w) than 224 x 224 every model resizes to the frame itself."""
    at_frame = {} if size == (SIZE, SIZE) else {"min_size": size[0], "max_size": max(size)}
    if name in OOGNET_CONFIGS:
        model = oognet(N_CLASSES, pretrained=False, **OOGNET_CONFIGS[name], **at_frame)
    else:
        model = fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None,
                                        num_classes=N_CLASSES + 1,
                                        **({"min_size": SIZE, "max_size": SIZE} | at_frame))
    model.roi_heads.detections_per_img = detections
    return model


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


def bench_inference(name: str, settings: BenchSettings,
                    size: tuple[int, int] = (SIZE, SIZE)) -> dict[str, Any]:
    """Latency of one frame of ``size`` through model ``name``: a result row."""
    device = torch.device(settings.device)
    model = build(name, settings.detections, size).to(device).eval()
    rgb, depth = (x.to(device) for x in frame(0, size))
    image = rgb.float() / 255
    last: list[list[dict[str, Tensor]]] = []

    def call(_: None) -> None:
        last[:] = [model([rgb], [depth]) if name in OOGNET_CONFIGS else model([image])]

    with torch.no_grad():
        timing = time_calls(call, [None] * settings.runs, warmup=settings.warmup, device=device)
    return {"benchmark": "inference", "model": name, "frame": frame_name(size),
            "network_input_px": network_input(model), "device": settings.device, "batch": 1,
            **timing.row(), "detections": int(last[0][0]["boxes"].shape[0]),
            "peak_memory_mb": "", "memory": ""}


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
          sizes: Sequence[tuple[int, int]] = ((SIZE, SIZE),)) -> list[dict[str, Any]]:
    """Inference rows of every model at every frame size, then the training-step rows of the
    OOGNet configurations among ``models`` (224 x 224, one fresh process each).

    Parameters
    ----------
    models : sequence of str
        Names of :data:`MODELS`.
    settings : BenchSettings
        Device, threads, timed and warm-up calls, batch and detections.
    sizes : sequence of (int, int)
        Frame sizes (h, w) of the inference rows.

    Returns
    -------
    list of dict
        One row per benchmark, times in milliseconds (:meth:`bcirun.timing.Timing.row`).
    """
    torch.set_num_threads(settings.threads)
    rows = [bench_inference(name, settings, size) for size in sizes for name in models]
    train = [name for name in models if name in OOGNET_CONFIGS]
    with multiprocessing.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        rows += pool.starmap(bench_train_step, [(name, settings) for name in train])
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
    (OOGNet's median over Faster R-CNN's), for the models that were timed."""
    lines = []
    for size in dict.fromkeys(r["frame"] for r in rows if r["benchmark"] == "inference"):
        medians = {r["model"]: r["median_ms"] for r in rows
                   if r["benchmark"] == "inference" and r["frame"] == size}
        named = {SUMMARY_NAMES[m]: ms for m, ms in medians.items() if m in SUMMARY_NAMES}
        lines += [f"{n}_{size}: {ms} ms" for n, ms in named.items()]
        if len(named) == 2:
            lines.append(f"ratio_{size}: {named['oognet_r101'] / named['frcnn_r50_fpn']:.2f}")
    return lines
