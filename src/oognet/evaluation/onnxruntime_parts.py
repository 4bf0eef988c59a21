"""ONNX Runtime against torch on OOGNet's heavy parts: is it the faster CPU inference engine?

Each of the fast path's heavy parts (:func:`oognet.model.inference.heavy_parts`: the two
streams, the RPN's 3x3 convolution, the class/box head's FC layers, the grasp trunk; they
hold nearly all of a frame's arithmetic) is run by torch and by its ONNX Runtime copy, as
``engine="onnxruntime"`` runs it (:func:`oognet.model.inference.onnxruntime_copies`), on the
very input it receives in one fast-path call on the benchmark's frame. Both engines are
timed side by side (:func:`bcirun.timing.time_side_by_side`) with the same number of threads,
the ONNX Runtime call including its conversions from and to torch tensors, and the largest
difference of their outputs (relative to the output's largest magnitude) says whether they
compute the same thing. The parts' sum bounds what replacing torch by ONNX Runtime for them
could save in the whole call; the whole call with either engine is timed by
:func:`oognet.evaluation.latency.bench_inference`.

Needs the optional packages ``onnxruntime`` and ``onnxscript`` (the ``onnx`` extra).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor, nn

from bcirun.timing import time_side_by_side
from oognet.model import OOGNet
from oognet.model.inference import heavy_parts, onnxruntime_copies


def part_inputs(model: OOGNet, rgb: Tensor, depth: Tensor) -> dict[str, Tensor]:
    """The input each of ``model``'s :func:`heavy_parts` receives in one call on the frame
    (uint8 ``(3, h, w)`` RGB and depth), by part name; a part called twice keeps its first."""
    seen: dict[str, Tensor] = {}

    def keep(name: str) -> Callable[[nn.Module, tuple[Tensor, ...]], None]:
        def hook(_: nn.Module, args: tuple[Tensor, ...]) -> None:
            seen.setdefault(name, args[0].detach().clone())
        return hook

    hooks = [getattr(owner, key).register_forward_pre_hook(keep(name))
             for name, (owner, key) in heavy_parts(model).items()]
    try:
        with torch.no_grad():
            model([rgb], [depth])
    finally:
        for h in hooks:
            h.remove()
    return seen


def _caller(part: nn.Module, x: Tensor) -> Callable[[None], Tensor]:
    """``part(x)`` under inference mode, as a call of the timing helper."""
    def call(_: None) -> Tensor:
        with torch.inference_mode():
            return part(x)
    return call


def compare_parts(model: OOGNet, rgb: Tensor, depth: Tensor, *, runs: int, warmup: int,
                  threads: int) -> list[dict[str, Any]]:
    """Time every heavy part of ``model`` (a float32 fast-path OOGNet on the CPU) in torch and
    in ONNX Runtime side by side, on its input from one call on the frame.

    Parameters
    ----------
    model : OOGNet
        The model as it is timed (:func:`oognet.model.inference.optimise_for_inference`).
    rgb, depth : Tensor
        The frame, uint8 ``(3, h, w)`` each.
    runs, warmup : int
        Timed and untimed calls of each engine per part.
    threads : int
        Torch's and ONNX Runtime's intra-op threads.

    Returns
    -------
    list of dict
        One row per part: ``part``, ``input_shape``, the median and p90 of each engine (ms),
        ``speedup`` (torch's median over ONNX Runtime's) and ``max_rel_diff``.
    """
    torch.set_num_threads(threads)
    inputs = part_inputs(model, rgb, depth)
    copies = onnxruntime_copies(model)
    rows = []
    for name, (owner, key) in heavy_parts(model).items():
        x = inputs[name]
        calls = {"torch": _caller(getattr(owner, key), x),
                 "onnxruntime": _caller(copies[name], x)}
        timings = time_side_by_side(calls, [None] * runs, warmup=warmup)
        ref, out = calls["torch"](None), calls["onnxruntime"](None)
        diff = ((out - ref).abs().max() / ref.abs().max().clamp_min(1e-12)).item()
        t, o = timings["torch"], timings["onnxruntime"]
        rows.append({"part": name, "input_shape": "x".join(map(str, x.shape)),
                     "torch_median_ms": round(t.median_ms, 1), "torch_p90_ms": round(t.p90_ms, 1),
                     "onnxruntime_median_ms": round(o.median_ms, 1),
                     "onnxruntime_p90_ms": round(o.p90_ms, 1),
                     "speedup": round(t.median_ms / o.median_ms, 2),
                     "max_rel_diff": float(f"{diff:.2e}"), "threads": threads})
    return rows


def parts_total(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row of the parts' summed medians (what torch's and ONNX Runtime's whole share of a
    call would be)."""
    torch_ms = sum(r["torch_median_ms"] for r in rows)
    ort_ms = sum(r["onnxruntime_median_ms"] for r in rows)
    return {"part": "all heavy parts", "input_shape": "", "torch_median_ms": round(torch_ms, 1),
            "torch_p90_ms": "", "onnxruntime_median_ms": round(ort_ms, 1),
            "onnxruntime_p90_ms": "", "speedup": round(torch_ms / ort_ms, 2),
            "max_rel_diff": max(r["max_rel_diff"] for r in rows), "threads": rows[0]["threads"]}
