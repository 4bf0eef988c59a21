"""ONNX Runtime as the engine of OOGNet's heavy parts (``engine="onnxruntime"`` of
:func:`oognet.model.inference.optimise_for_inference`).

Each heavy part (:func:`oognet.model.inference.heavy_parts`: the two streams, the RPN's 3x3
convolution, the class/box head's FC layers or ResNet trunk, the grasp trunk) is exported
once to ONNX (``torch.onnx.export``, the ``torch.export`` based exporter, float32) with its
batch, and for convolutional parts its height and width, left dynamic, since the number of
proposals and detections and the frame size change from call to call; ONNX Runtime's CPU
execution provider runs it. The rest of the model (RoIAlign, anchors, NMS, decoding) stays in
torch. Both engines compute in float32, so the outputs equal the torch fast path's up to
float rounding.

Needs the optional packages ``onnxruntime`` and ``onnxscript`` (the exporter's): the
``onnx`` extra.
"""

from __future__ import annotations

import contextlib
import io
import math
from typing import Any

import torch
from torch import Tensor, nn
from torch.export import Dim

INSTALL = "pip install onnxruntime onnxscript  (the project's 'onnx' extra)"


def onnxruntime_module() -> Any:
    """The ``onnxruntime`` module, or an ImportError saying what to install."""
    try:
        import onnxruntime
        import onnxscript  # noqa: F401  (torch.onnx.export's dynamo exporter needs it)
    except ImportError as err:
        raise ImportError(f"ONNX Runtime needs onnxruntime and onnxscript ({err.name} is "
                          f"missing): {INSTALL}") from err
    return onnxruntime


def example_input(part: nn.Module, channels: int | None = None
                  ) -> tuple[Tensor, dict[int, Any]]:
    """An input of the right size for ``part`` and the dimensions left dynamic: for a part
    that starts with a convolution ``(2, C, 16, 16)`` with batch, height and width dynamic;
    for one that starts with a linear layer on a flattened ``(R, channels, s, s)`` map (the
    class/box head's ``TwoMLPHead`` on the reduced ROIs) only the batch."""
    first = next(m for m in part.modules() if isinstance(m, nn.Conv2d | nn.Linear))
    if isinstance(first, nn.Conv2d):
        return torch.zeros(2, first.in_channels, 16, 16), {0: Dim.DYNAMIC, 2: Dim.DYNAMIC,
                                                          3: Dim.DYNAMIC}
    side = math.isqrt(first.in_features // channels) if channels else 0
    if not channels or channels * side * side != first.in_features:
        raise ValueError(f"{type(part).__name__} starts with a linear layer of "
                         f"{first.in_features} inputs: give the channels of its (R, C, s, s) "
                         f"input (got {channels})")
    return torch.zeros(2, channels, side, side), {0: Dim.DYNAMIC}


def onnx_session(part: nn.Module, example: Tensor, dynamic: dict[int, Any] | None = None,
                 threads: int | None = None) -> Any:
    """An ONNX Runtime CPU session of ``part`` exported (float32) at ``example``, with the
    dimensions of ``dynamic`` left free, on ``threads`` intra-op threads (torch's count by
    default). Its threads sleep between calls instead of spinning, since torch's own
    threads run the rest of the model on the same cores right after each call."""
    ort = onnxruntime_module()
    with contextlib.redirect_stdout(io.StringIO()), torch.no_grad():  # the exporter's log
        program = torch.onnx.export(part, (example,), dynamo=True, verbose=False,
                                    dynamic_shapes=(dynamic,) if dynamic else None)
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads or torch.get_num_threads()
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(program.model_proto.SerializeToString(), options,
                                providers=["CPUExecutionProvider"])


class OnnxRuntimePart(nn.Module):
    """``part`` (one float32 tensor in, one out) run by ONNX Runtime on the CPU; ``channels``
    as in :func:`example_input`, ``threads`` as in :func:`onnx_session`.

    The part is exported when this is built (seconds for a ResNet deep end) and not kept:
    the module holds the session only, so it has no parameters and cannot be copied.
    """

    def __init__(self, part: nn.Module, channels: int | None = None,
                 threads: int | None = None) -> None:
        super().__init__()
        example, dynamic = example_input(part, channels)
        self.session = onnx_session(part.eval(), example, dynamic, threads)
        self.input_name = self.session.get_inputs()[0].name

    def forward(self, x: Tensor) -> Tensor:
        if x.device.type != "cpu":
            raise RuntimeError(f"engine='onnxruntime' runs on the CPU; got a tensor on "
                               f"{x.device}")
        out = self.session.run(None, {self.input_name: x.float().contiguous().numpy()})[0]
        return torch.from_numpy(out)

    def __deepcopy__(self, memo: dict[int, Any]) -> OnnxRuntimePart:
        raise TypeError("an OnnxRuntimePart holds an ONNX Runtime session and cannot be copied: "
                        "copy the model before optimise_for_inference")
