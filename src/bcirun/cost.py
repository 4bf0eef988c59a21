"""What one call costs, counted rather than timed: floating-point operations and the bytes its
operators read and write, and the roofline bound they set on an accelerator's time. The
device-free estimate of a model's speed on a GPU that is not here.

* **FLOPs**: :class:`torch.utils.flop_counter.FlopCounterMode` (convolutions and matrix
  products, 2 FLOP per multiply-add; element-wise work is not counted).
* **Memory traffic**: the bytes of every aten operator's tensor inputs and outputs, summed
  over the call (views, which move nothing, excluded). That is what an eager run moves if no
  operator's output is still in cache for the next one and no operators are fused, so an upper
  bound for eager execution; a weight counts once per use. Counted in the dtype the call runs
  in: half for bf16 or fp16.
* **Roofline bound**: ``max(FLOPs / peak, bytes / bandwidth)``, the least time a device with
  that peak arithmetic rate and memory bandwidth needs, ignoring kernel launches and
  synchronisation; real batch-1 inference is slower.
* **Host overhead**: eager PyTorch spends host time on every operator it launches (of the
  order of 10 us per operator; CUDA graphs or a compiled program remove most of it), so at
  batch 1 a model of many small operators is bound by ``operators x`` that time instead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_flatten
from torch.utils.flop_counter import FlopCounterMode


@dataclass(frozen=True)
class Device:
    """An accelerator's datasheet figures: peak dense arithmetic (TFLOP/s) in the precision
    named and memory bandwidth (TB/s)."""

    name: str
    precision: str
    peak_tflops: float
    bandwidth_tb_s: float

    @property
    def traffic_scale(self) -> float:
        """Bytes per float32 byte in the device's precision: 0.5 for bf16 and fp16."""
        return 0.5 if self.precision in ("bf16", "fp16") else 1.0


#: NVIDIA's published figures: H100 SXM5 (H100 datasheet: 989 TFLOP/s dense BF16 on tensor
#: cores, 3.35 TB/s HBM3) and GTX 1080 Ti, the thesis' card (11.3 TFLOP/s FP32, 484 GB/s).
DEVICES = (Device("H100 SXM", "bf16", 989.0, 3.35),
           Device("GTX 1080 Ti", "fp32", 11.3, 0.484))


HOST_US_PER_OPERATOR = 10.0  # eager PyTorch's host time per launched operator (order of)


@dataclass(frozen=True)
class Cost:
    """FLOPs and bytes moved by one call (see the module docstring), and its operator count."""

    flops: int
    bytes_moved: int
    operators: int

    def bound_ms(self, device: Device, bytes_scale: float = 1.0) -> float:
        """The roofline bound on ``device`` in ms; ``bytes_scale`` rescales the traffic to
        the device's precision (0.5 for a float32 count run in bf16)."""
        compute = self.flops / (device.peak_tflops * 1e12)
        memory = self.bytes_moved * bytes_scale / (device.bandwidth_tb_s * 1e12)
        return 1e3 * max(compute, memory)

    def host_ms(self, us_per_operator: float = HOST_US_PER_OPERATOR) -> float:
        """The eager host overhead in ms: ``operators x us_per_operator``."""
        return self.operators * us_per_operator / 1e3


class _Traffic(TorchDispatchMode):
    """Sums the bytes of the tensor inputs and outputs of every non-view aten operator."""

    def __init__(self) -> None:
        super().__init__()
        self.bytes_moved = 0
        self.operators = 0

    def __torch_dispatch__(self, func: Any, types: Any, args: tuple = (),
                           kwargs: dict | None = None) -> Any:
        out = func(*args, **(kwargs or {}))
        if not func.is_view:
            leaves = tree_flatten((args, kwargs, out))[0]
            self.bytes_moved += sum(t.nbytes for t in leaves if isinstance(t, torch.Tensor))
            self.operators += 1
        return out


def measure_cost(call: Callable[[], Any]) -> Cost:
    """The :class:`Cost` of one ``call()`` (run once, under ``torch.no_grad``)."""
    with torch.no_grad(), FlopCounterMode(display=False) as flops, _Traffic() as traffic:
        call()
    return Cost(int(flops.get_total_flops()), traffic.bytes_moved, traffic.operators)
