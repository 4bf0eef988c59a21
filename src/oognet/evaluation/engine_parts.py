"""Other engines against torch on OOGNet's heavy parts: is one of them faster on the CPU?

Each of the fast path's heavy parts (:func:`oognet.model.inference.heavy_parts`: the two
streams, the RPN's 3x3 convolution, the class/box head's FC layers, the grasp trunk; they
hold nearly all of a frame's arithmetic) is run by eager torch and by a copy in another
engine, on the very input it receives in one fast-path call on the benchmark's frame:

* ``"onnxruntime"``: the part's ONNX Runtime copy, as ``engine="onnxruntime"`` runs it
  (:func:`oognet.model.inference.onnxruntime_copies`; the call includes the conversions from
  and to torch tensors; needs the ``onnx`` extra);
* ``"inductor"``: ``torch.compile`` of the part (inductor, compiled for the input's shape, with
  inductor's freezing, which folds the weights in as constants and fuses each convolution with
  its ReLU and residual addition in oneDNN; needs a C++ compiler). Every new input shape
  compiles again (seconds), so it is measured here, not offered as an engine of the model.

Both engines are timed side by side (:func:`bcirun.timing.time_side_by_side`, calls
interleaved) with the same number of threads, and the largest difference of their outputs
(relative to the output's largest magnitude) says whether they compute the same thing. The
parts' sum bounds what replacing torch for them could save in the whole call; the whole call
on ONNX Runtime is timed by :func:`oognet.evaluation.latency.bench_inference`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import torch
from torch import Tensor, nn

from bcirun.tables import markdown_table
from bcirun.timing import time_side_by_side
from oognet.evaluation.latency import BenchSettings, frame, frame_name, inference_model
from oognet.model import OOGNet
from oognet.model.inference import heavy_parts, onnxruntime_copies

COMPARED_ENGINES = ("onnxruntime", "inductor")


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


class InductorPart(nn.Module):
    """``torch.compile`` of ``part`` with inductor's freezing: the first call compiles under
    ``torch._inductor.config.patch(freezing=True)`` (the ``options`` argument of
    ``torch.compile`` does not reach freezing), later calls of the same shape reuse it."""

    def __init__(self, part: nn.Module) -> None:
        super().__init__()
        self.compiled = torch.compile(part, dynamic=False)

    def forward(self, x: Tensor) -> Tensor:
        import torch._inductor.config as inductor_config

        with inductor_config.patch(freezing=True):
            return self.compiled(x)


def engine_copies(model: OOGNet, engine: str) -> dict[str, nn.Module]:
    """Each of ``model``'s :func:`heavy_parts` run by ``engine`` (see the module), by name;
    ``model`` is not changed (the inductor versions hold the parts themselves)."""
    if engine == "onnxruntime":
        return onnxruntime_copies(model)
    if engine == "inductor":
        return {name: InductorPart(getattr(owner, key))
                for name, (owner, key) in heavy_parts(model).items()}
    raise ValueError(f"engine must be one of {COMPARED_ENGINES}, got {engine!r}")


def _caller(part: nn.Module, x: Tensor) -> Callable[[None], Tensor]:
    """``part(x)`` under inference mode, as a call of the timing helper."""
    def call(_: None) -> Tensor:
        with torch.inference_mode():
            return part(x)
    return call


def compare_parts(model: OOGNet, rgb: Tensor, depth: Tensor, *, engine: str = "onnxruntime",
                  runs: int, warmup: int, threads: int) -> list[dict[str, Any]]:
    """Time every heavy part of ``model`` (a float32 fast-path OOGNet on the CPU) in eager
    torch and in ``engine`` side by side, on its input from one call on the frame.

    Parameters
    ----------
    model : OOGNet
        The model as it is timed (:func:`oognet.model.inference.optimise_for_inference`).
    rgb, depth : Tensor
        The frame, uint8 ``(3, h, w)`` each.
    engine : {"onnxruntime", "inductor"}
        The engine compared with eager torch (see the module).
    runs, warmup : int
        Timed and untimed calls of each engine per part.
    threads : int
        The intra-op threads of both engines.

    Returns
    -------
    list of dict
        One row per part: ``part``, ``input_shape``, ``engine``, the median and p90 of eager
        torch (``torch_*_ms``) and of the engine (``engine_*_ms``), ``speedup`` (torch's median
        over the engine's) and ``max_rel_diff``.
    """
    torch.set_num_threads(threads)
    inputs = part_inputs(model, rgb, depth)
    copies = engine_copies(model, engine)
    rows = []
    for name, (owner, key) in heavy_parts(model).items():
        x = inputs[name]
        calls = {"torch": _caller(getattr(owner, key), x),
                 engine: _caller(copies[name], x)}
        timings = time_side_by_side(calls, [None] * runs, warmup=warmup)
        ref, out = calls["torch"](None), calls[engine](None)
        diff = ((out - ref).abs().max() / ref.abs().max().clamp_min(1e-12)).item()
        t, o = timings["torch"], timings[engine]
        rows.append({"part": name, "input_shape": "x".join(map(str, x.shape)), "engine": engine,
                     "torch_median_ms": round(t.median_ms, 1), "torch_p90_ms": round(t.p90_ms, 1),
                     "engine_median_ms": round(o.median_ms, 1),
                     "engine_p90_ms": round(o.p90_ms, 1),
                     "speedup": round(t.median_ms / o.median_ms, 2),
                     "max_rel_diff": float(f"{diff:.2e}"), "threads": threads})
    return rows


def parts_total(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row of the parts' summed medians (what eager torch's and the engine's whole share
    of a call would be)."""
    torch_ms = sum(r["torch_median_ms"] for r in rows)
    engine_ms = sum(r["engine_median_ms"] for r in rows)
    return {"part": "all heavy parts", "input_shape": "", "engine": rows[0]["engine"],
            "torch_median_ms": round(torch_ms, 1), "torch_p90_ms": "",
            "engine_median_ms": round(engine_ms, 1), "engine_p90_ms": "",
            "speedup": round(torch_ms / engine_ms, 2),
            "max_rel_diff": max(r["max_rel_diff"] for r in rows), "threads": rows[0]["threads"]}


def engine_report(engine: str, sizes: Sequence[tuple[int, int]], settings: BenchSettings
                  ) -> tuple[str, list[str]]:
    """:func:`compare_parts` of OOGNet ResNet-101's float32 fast path (the benchmark's model
    and frame) in ``engine`` at every frame size, with :func:`parts_total`, as Markdown, and
    one ``<engine>_parts_<frame>: <x>`` line per frame."""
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
