"""OOGNet's fast inference path: a copy of a trained model that computes the same detections and
grasps as the eager model (up to float rounding) in less time on the CPU.

:func:`optimise_for_inference` changes only how the eval-mode outputs are computed, never what
they are, and leaves the model it is given untouched (training, losses and checkpoints use
that one):

* **Batch norm folded** into the convolution before it (:func:`fold_batch_norm_`): frozen or
  eval-mode batch norm is a per-channel affine map, so ``bn(conv(x))`` is one convolution with
  scaled weights and a bias. Every ResNet block of the streams and of the grasp trunk loses
  two passes over its activations.
* **The class/box head's 1×1 reduction before ROI pooling** (``roi_heads.pool_reduced``,
  :meth:`oognet.model.heads.RoIBoxHead.from_reduced`): the map is reduced once (1024 -> 256
  channels for ResNet-101) and the proposals are pooled from the reduced map, instead of
  pooling 1024 channels per proposal and reducing every pooled ROI (300 proposals x 14 x 14
  cells at 224 px: a 300x larger convolution than the map's 28 x 28 cells).
* **channels_last** weights (optional): oneDNN's convolutions run faster on NHWC activations.
* **RoIAlign as two matrix products per ROI** (:class:`~oognet.model.separable_roi_align.
  SeparableRoIPool`): RoIAlign with a fixed sampling ratio is separable into a row and a
  column weight matrix, ``A_y F A_x^T``, which oneDNN/MKL multiply on all threads, instead of
  torchvision's CPU kernel's scattered bilinear reads on one thread; the same features up to
  float rounding. Without it (``separable_pooling=False``) the boxes can instead be split into
  one chunk per torch thread and pooled concurrently by torchvision's kernel
  (:class:`SplitRoIPool`, bit for bit the eager features).
* **The heads' fully connected layers through oneDNN** (:class:`OneDnnLinear`): torch computes
  a float32 ``nn.Linear`` on the CPU with MKL's SGEMM, which on an AMD CPU can run at about
  half the rate of oneDNN's matrix product (``docs/results/oognet_profile.md``); the same
  product in oneDNN, same weights.
* **Detections below a score dropped before the grasp branch** (``min_score``, when given):
  the grasp branch costs a ResNet deep end per detection, and a caller that keeps only
  confident detections (the online system) need not pay for the others.

One option changes the outputs, within bfloat16 rounding, and is therefore off by default:
``precision="bfloat16"`` runs the convolution and matrix-product heavy parts (the two
streams, the RPN's 3x3 convolution, the class/box head's FC layers or ResNet trunk, the grasp
trunk) in bfloat16, which oneDNN computes with the CPU's AVX-512 BF16 instructions (or the
GPU's tensor cores) at up to twice the float32 rate. A CPU without AVX-512 (AVX2 only) has no
fast bfloat16 kernels: there the option is several times slower than float32, and
:class:`LowPrecision` warns on its first call (:func:`cpu_has_fast_bfloat16`). Every other
part (RoIAlign, anchors, box decoding, NMS, the grasp decoder) stays float32, and so are all
outputs. Whether the rounding matters is measured on a trained model's mAPg
(``bench_oognet.py --mapg``).

``engine="onnxruntime"`` (an option, off by default) runs the same heavy parts in ONNX
Runtime instead of torch (:mod:`oognet.model.onnx_engine`), in float32: the same outputs up to
float rounding (``bench_oognet.py --onnxruntime`` times both engines).

The folded copy has no batch-norm parameters left, so its state dict is not a checkpoint:
save the model it was made from (:func:`oognet.model.export.save_oognet`).
"""

from __future__ import annotations

import copy
import warnings
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn.utils.fusion import fuse_conv_bn_weights
from torchvision.ops import FrozenBatchNorm2d

from oognet.model.heads import RoIBoxHead, RoIResNetHead
from oognet.model.model import OOGNet
from oognet.model.onnx_engine import OnnxRuntimePart
from oognet.model.separable_roi_align import SeparableRoIPool

BATCH_NORMS = (nn.BatchNorm2d, FrozenBatchNorm2d)
PRECISIONS = {"float32": torch.float32, "bfloat16": torch.bfloat16}
ENGINES = ("torch", "onnxruntime")


def _conv_bn_pairs(module: nn.Module) -> list[tuple[str, str]]:
    """Names of (convolution, batch norm) children applied one after the other: neighbours in
    an ``nn.Sequential`` (the stream's ``conv1, bn1``, a shortcut's ``downsample``), and
    ``convN`` / ``bnN`` of a torchvision ResNet block."""
    names = [name for name, _ in module.named_children()]
    if isinstance(module, nn.Sequential):
        return list(zip(names, names[1:], strict=False))
    return [(name, f"bn{name[4:]}") for name in names
            if name.startswith("conv") and f"bn{name[4:]}" in names]


def fold_batch_norm_(module: nn.Module) -> int:
    """Fold every batch norm that follows a convolution in ``module`` (in place) into that
    convolution's weight and bias, replacing it by ``nn.Identity``; returns how many.

    ``nn.BatchNorm2d`` must be in eval mode (its running statistics are what is folded)."""
    folded = 0
    for parent in list(module.modules()):
        children = dict(parent.named_children())
        for conv_name, bn_name in _conv_bn_pairs(parent):
            conv, bn = children[conv_name], children[bn_name]
            if not isinstance(conv, nn.Conv2d) or not isinstance(bn, BATCH_NORMS):
                continue
            if isinstance(bn, nn.BatchNorm2d) and (bn.training or bn.running_mean is None):
                raise ValueError(f"{bn_name}: batch norm in training mode or without running "
                                 f"statistics cannot be folded; call model.eval() first")
            weight = bn.weight if bn.weight is not None else torch.ones_like(bn.running_var)
            bias = bn.bias if bn.bias is not None else torch.zeros_like(bn.running_mean)
            conv.weight, conv.bias = fuse_conv_bn_weights(
                conv.weight, conv.bias, bn.running_mean, bn.running_var, bn.eps, weight, bias)
            setattr(parent, bn_name, nn.Identity())
            folded += 1
    return folded


@cache
def _pool_threads(workers: int) -> ThreadPoolExecutor:
    """One process-wide thread pool per worker count (a module holding a pool could not be
    deep-copied or pickled)."""
    return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="oognet-roi-pool")


class SplitRoIPool(nn.Module):
    """``pool`` (a ``MultiScaleRoIAlign``) with every image's boxes split into one chunk per
    worker and the chunks pooled concurrently: the same ``(R, C, s, s)`` features in the same
    order (image by image, box by box) as ``pool`` itself.

    ``workers`` defaults to torch's thread count at call time; with one worker, or fewer
    boxes than two per worker, it calls ``pool`` directly.
    """

    def __init__(self, pool: nn.Module, workers: int | None = None) -> None:
        super().__init__()
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.pool = pool
        self.workers = workers

    def forward(self, features: dict[str, Tensor], boxes: list[Tensor],
                image_shapes: list[tuple[int, int]]) -> Tensor:
        workers = self.workers or torch.get_num_threads()
        if workers < 2 or sum(b.shape[0] for b in boxes) < 2 * workers:
            return self.pool(features, boxes, image_shapes)
        split = [b.tensor_split(workers) for b in boxes]  # image -> its chunks
        chunks = [[parts[k] for parts in split] for k in range(workers)]  # chunk -> images
        pending = [_pool_threads(workers).submit(self.pool, features, c, image_shapes)
                   for c in chunks[1:]]
        pooled = [self.pool(features, chunks[0], image_shapes),
                  *(p.result() for p in pending)]
        per_chunk = [out.split([b.shape[0] for b in c])
                     for out, c in zip(pooled, chunks, strict=True)]
        return torch.cat([per_chunk[k][i] for i in range(len(boxes)) for k in range(workers)])


@cache
def cpu_has_fast_bfloat16() -> bool:
    """Whether oneDNN has fast bfloat16 kernels on this CPU (AVX-512 and up); on an AVX2-only
    CPU torch computes bfloat16 convolutions with generic code far slower than float32."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


@cache
def _warn_slow_bfloat16() -> None:
    """Warn, once per process, that bfloat16 on this CPU is slower than float32."""
    warnings.warn(f"precision='bfloat16' on a CPU without fast bfloat16 kernels (torch's CPU "
                  f"capability: {torch.backends.cpu.get_cpu_capability()}): this runs several "
                  "times slower than precision='float32'", RuntimeWarning, stacklevel=3)


class LowPrecision(nn.Module):
    """``module`` (one tensor in, one out) with its parameters in ``dtype``: its input is
    cast to ``dtype`` and its output back to float32. Warns once if it runs bfloat16 on a CPU
    without fast kernels for it (:func:`cpu_has_fast_bfloat16`)."""

    def __init__(self, module: nn.Module, dtype: torch.dtype) -> None:
        super().__init__()
        self.module = module.to(dtype)
        self.dtype = dtype

    def forward(self, x: Tensor) -> Tensor:
        if (x.device.type == "cpu" and self.dtype == torch.bfloat16
                and not cpu_has_fast_bfloat16()):
            _warn_slow_bfloat16()
        return self.module(x.to(self.dtype)).float()


class OneDnnLinear(nn.Linear):
    """``nn.Linear`` whose float32 CPU product runs in oneDNN (``mkldnn._linear_pointwise``,
    the kernel inductor calls for a linear layer) instead of MKL's SGEMM; any other dtype or
    device, an input of other than 2 dimensions, one that needs gradients, and tracing (ONNX
    export, ``torch.compile``, which choose their own kernels) take ``nn.Linear``'s own path.
    Same weights, same result up to float rounding."""

    @classmethod
    def from_linear(cls, linear: nn.Linear) -> OneDnnLinear:
        """The layer computing what ``linear`` computes, sharing its parameters."""
        layer = cls(linear.in_features, linear.out_features, bias=linear.bias is not None,
                    device="meta")  # no weights allocated: they are the ones of ``linear``
        layer.weight, layer.bias = linear.weight, linear.bias
        return layer

    def forward(self, x: Tensor) -> Tensor:
        if (x.device.type == "cpu" and x.dtype == self.weight.dtype == torch.float32
                and x.dim() == 2 and torch.backends.mkldnn.is_available()
                and not (torch.is_grad_enabled() and (x.requires_grad
                                                       or self.weight.requires_grad))
                and not (torch.compiler.is_compiling() or torch.jit.is_tracing())):
            return torch.ops.mkldnn._linear_pointwise(x, self.weight, self.bias, "none", [], "")
        return super().forward(x)


def onednn_linear_(module: nn.Module) -> int:
    """Replace every ``nn.Linear`` under ``module`` by its :class:`OneDnnLinear`, in place;
    returns how many were replaced."""
    found = [(parent, name, child) for parent in module.modules()
             for name, child in parent.named_children() if type(child) is nn.Linear]
    for parent, name, child in found:
        setattr(parent, name, OneDnnLinear.from_linear(child))
    return len(found)


def heavy_parts(model: OOGNet) -> dict[str, tuple[nn.Module, str]]:
    """``model``'s convolution and matrix-product heavy parts (see the module docstring) by
    name, each as ``(owner, key)``: the part is ``getattr(owner, key)``, so that it can be
    replaced in place. The class/box head's 1x1 reduction is not one (it runs on the whole
    map in :meth:`~oognet.model.heads.RoIBoxHead.reduce_map`)."""
    heads = model.roi_heads
    parts = {"rgb_stream": (model.backbone, "rgb_stream"),
             "depth_stream": (model.backbone, "depth_stream"),
             "rpn_conv": (model.rpn.head, "conv")}
    if isinstance(heads.box_head, RoIBoxHead):
        parts["box_head"] = (heads.box_head, "3")  # the two FC layers
    elif isinstance(heads.box_head, RoIResNetHead):
        parts["box_head"] = (heads.box_head, "0")  # the ResNet trunk
    parts["grasp_trunk"] = (heads.grasp_head, "trunk")
    return parts


def onnxruntime_copies(model: OOGNet) -> dict[str, OnnxRuntimePart]:
    """An ONNX Runtime copy (:class:`~oognet.model.onnx_engine.OnnxRuntimePart`) of each of
    ``model``'s :func:`heavy_parts`, by name; ``model`` is not changed."""
    heads = model.roi_heads
    reduced = heads.box_head[0].out_channels if isinstance(heads.box_head, RoIBoxHead) else None
    return {name: OnnxRuntimePart(getattr(owner, key), reduced if name == "box_head" else None)
            for name, (owner, key) in heavy_parts(model).items()}


def _lower_precision_(model: OOGNet, dtype: torch.dtype) -> None:
    """Wrap ``model``'s :func:`heavy_parts` in :class:`LowPrecision`."""
    for owner, key in heavy_parts(model).values():
        setattr(owner, key, LowPrecision(getattr(owner, key), dtype))


def optimise_for_inference(model: OOGNet, fold_bn: bool = True, pool_reduced: bool = True,
                           channels_last: bool = True, separable_pooling: bool = True,
                           split_pooling: bool = True, onednn_linear: bool = True,
                           precision: str = "float32", min_score: float | None = None,
                           engine: str = "torch") -> OOGNet:
    """An eval-mode copy of ``model`` with the fast inference path (see the module docstring).

    Parameters
    ----------
    model : OOGNet
        Any OOGNet; it is copied, not changed.
    fold_bn : bool
        Fold batch norm into the convolutions.
    pool_reduced : bool
        Reduce the merged map before pooling the proposals (the ``mlp`` class/box head; the
        ``resnet`` ablation head has no reduction and ignores it).
    channels_last : bool
        Store the convolution weights as channels_last (NHWC).
    separable_pooling : bool
        Compute the ROI pooling as two matrix products per ROI on the CPU
        (:class:`~oognet.model.separable_roi_align.SeparableRoIPool`).
    split_pooling : bool
        Without ``separable_pooling``: pool the ROIs with torchvision's kernel on all torch
        threads (:class:`SplitRoIPool`).
    onednn_linear : bool
        Run the heads' float32 fully connected layers in oneDNN on the CPU
        (:class:`OneDnnLinear`).
    precision : {"float32", "bfloat16"}
        The number format of the heavy parts; ``"bfloat16"`` changes the outputs by its
        rounding (see the module docstring).
    min_score : float, optional
        Drop the detections scoring below it before the grasp branch runs on them (which costs
        a ResNet deep end per detection), instead of after. The class-wise NMS only lets a
        box suppress lower-scored ones, so the detections kept are exactly those of the eager
        model scoring at least ``min_score``. ``None`` keeps the model's own threshold.
    engine : {"torch", "onnxruntime"}
        What runs the heavy parts: torch, or ONNX Runtime on the CPU (float32 only; needs the
        ``onnx`` extra; the parts are exported when the copy is made, and the copy cannot be
        copied again or moved off the CPU).

    Returns
    -------
    OOGNet
        The copy in eval mode; with ``precision="float32"`` its ``detect`` and eval call
        return the same detections and grasps as ``model.eval()`` up to float rounding.
    """
    if not isinstance(model, OOGNet):
        raise TypeError(f"model must be an OOGNet, got {type(model).__name__}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {tuple(PRECISIONS)}, got {precision!r}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine == "onnxruntime" and precision != "float32":
        raise ValueError(f"engine='onnxruntime' runs float32; got precision={precision!r}")
    fast = copy.deepcopy(model).eval()
    for p in fast.parameters():
        p.requires_grad_(False)
    if fold_bn:
        fold_batch_norm_(fast)
    fast.roi_heads.pool_reduced = pool_reduced and isinstance(fast.roi_heads.box_head,
                                                              RoIBoxHead)
    if min_score is not None:  # torchvision keeps scores > score_thresh: just below min_score
        below = float(np.nextafter(np.float32(min_score), np.float32(-np.inf)))
        fast.roi_heads.score_thresh = max(fast.roi_heads.score_thresh, below)
    if separable_pooling:
        fast.roi_heads.box_roi_pool = SeparableRoIPool(fast.roi_heads.box_roi_pool)
    elif split_pooling:
        fast.roi_heads.box_roi_pool = SplitRoIPool(fast.roi_heads.box_roi_pool)
    if precision != "float32":
        _lower_precision_(fast, PRECISIONS[precision])
    if engine == "onnxruntime":
        parts = heavy_parts(fast)
        for name, part in onnxruntime_copies(fast).items():
            setattr(*parts[name], part)
    if onednn_linear:
        onednn_linear_(fast.roi_heads)
    if channels_last:
        fast = fast.to(memory_format=torch.channels_last)
    return fast
