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

The folded copy has no batch-norm parameters left, so its state dict is not a checkpoint:
save the model it was made from (:func:`oognet.model.export.save_oognet`).
"""

from __future__ import annotations

import copy

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_weights
from torchvision.ops import FrozenBatchNorm2d

from oognet.model.heads import RoIBoxHead
from oognet.model.model import OOGNet

BATCH_NORMS = (nn.BatchNorm2d, FrozenBatchNorm2d)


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


def optimise_for_inference(model: OOGNet, fold_bn: bool = True, pool_reduced: bool = True,
                           channels_last: bool = True) -> OOGNet:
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

    Returns
    -------
    OOGNet
        The copy in eval mode; its ``detect`` and eval call return the same detections and
        grasps as ``model.eval()`` up to float rounding.
    """
    if not isinstance(model, OOGNet):
        raise TypeError(f"model must be an OOGNet, got {type(model).__name__}")
    fast = copy.deepcopy(model).eval()
    for p in fast.parameters():
        p.requires_grad_(False)
    if fold_bn:
        fold_batch_norm_(fast)
    fast.roi_heads.pool_reduced = pool_reduced and isinstance(fast.roi_heads.box_head,
                                                              RoIBoxHead)
    if channels_last:
        fast = fast.to(memory_format=torch.channels_last)
    return fast
