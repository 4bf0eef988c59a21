"""Faster R-CNN (Ren et al. 2015) on RGB, the object detector of the combined baselines of
Table 4.4 (thesis 4.7.3), built from torchvision's detection parts.

Shapes: ``N`` images, ``K`` object classes (background excluded), ``D`` detections.

``backbone="resnet50"`` is torchvision's ``fasterrcnn_resnet50_fpn`` (v1: ResNet-50 + FPN,
RPN, two-layer box head; the same parameters), ``"resnet18"`` the same on a ResNet-18 with a
128-channel FPN and a 256-wide box head for a CPU profile (the 256-channel FPN would cost
more than the ResNet-18 under it at these input sizes). Input
sizes and anchors follow OOGNet's profiles (``configs/model/oognet_profile/``), so
that every row of Table 4.4 sees images of the same size. Objects of 40-50 px at 640 x 480
shrink to 10-25 px there, so the anchors are torchvision's (32-512 px for 800 px inputs)
scaled by about ``min_size / 800``.

ImageNet weights come only from a local torchvision state-dict file; ``pretrained=False`` is
the explicit random start. Nothing is downloaded and nothing falls back silently.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor
from torch.utils.data import DataLoader, Dataset
from torchvision.models.detection import FasterRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.ops.feature_pyramid_network import LastLevelMaxPool

from bcirun.optim import OPTIMIZERS
from oognet.baselines.common import fit_epochs, model_device
from oognet.data.datamodule import collate
from oognet.data.dataset import Sample
from oognet.model.backbone import load_resnet
from oognet.optim import optimizer_and_schedule

DETECTOR_PROFILES: dict[str, dict[str, Any]] = {
    "resnet50": {"min_size": 224, "max_size": 320, "anchor_sizes": (8, 16, 32, 64, 128),
                 "rpn_post_nms_top_n": (2000, 1000), "rois_per_image": 512,
                 "box_representation": 1024, "fpn_channels": 256},
    "resnet18": {"min_size": 128, "max_size": 192, "anchor_sizes": (4, 8, 16, 32, 64),
                 "rpn_post_nms_top_n": (300, 100), "rois_per_image": 64,
                 "box_representation": 256, "fpn_channels": 128},
}


def resnet_fpn(backbone: str, pretrained: bool, weights_path: str | os.PathLike[str] | None,
               fpn_channels: int) -> BackboneWithFPN:
    """A torchvision ResNet with an FPN of ``fpn_channels`` on ``layer1``-``layer4`` plus a
    max-pooled top level (P2-P6), as torchvision's ``resnet_fpn_backbone``; the FPN width is
    free so that the CPU profile can halve it.

    With ImageNet weights the batch norms are frozen and only ``layer2``-``layer4`` train
    (torchvision's default of 3 trainable stages); from a random start everything trains with
    ordinary batch norm, which has no statistics worth freezing.
    """
    net = load_resnet(backbone, weights_path if pretrained else None, pretrained)
    if pretrained:
        for name, param in net.named_parameters():
            param.requires_grad_(name.startswith(("layer2", "layer3", "layer4")))
    widths = [getattr(net, f"layer{i}")[-1].conv1.in_channels for i in range(1, 5)]
    return BackboneWithFPN(net, {f"layer{i}": str(i - 1) for i in range(1, 5)}, widths,
                           fpn_channels, extra_blocks=LastLevelMaxPool())


def faster_rcnn(num_classes: int, backbone: str = "resnet50",
                weights_path: str | os.PathLike[str] | None = None, pretrained: bool = True,
                **overrides: Any) -> FasterRCNN:
    """Faster R-CNN for ``num_classes`` object classes (+ background) on an FPN ``backbone``
    (:func:`resnet_fpn`). ``box_representation`` is the width of the two-layer box head
    (torchvision: 1024). ``overrides`` replace :data:`DETECTOR_PROFILES` entries.
    """
    if not isinstance(num_classes, int) or num_classes < 1:
        raise ValueError(f"num_classes must be a positive int, got {num_classes!r}")
    if backbone not in DETECTOR_PROFILES:
        raise ValueError(f"backbone must be one of {tuple(DETECTOR_PROFILES)}, got {backbone!r}")
    if not isinstance(pretrained, bool):
        raise TypeError(f"pretrained must be a bool, got {type(pretrained).__name__}")
    unknown = set(overrides) - set(DETECTOR_PROFILES[backbone])
    if unknown:
        raise ValueError(f"unknown detector options {sorted(unknown)}; allowed: "
                         f"{sorted(DETECTOR_PROFILES[backbone])}")
    opts = {**DETECTOR_PROFILES[backbone], **overrides}
    fpn = resnet_fpn(backbone, pretrained, weights_path, opts["fpn_channels"])
    anchors = AnchorGenerator(tuple((int(s),) for s in opts["anchor_sizes"]),
                              ((0.5, 1.0, 2.0),) * len(opts["anchor_sizes"]))
    train_n, test_n = opts["rpn_post_nms_top_n"]
    resolution = 7  # torchvision's MultiScaleRoIAlign output side
    box_head = TwoMLPHead(fpn.out_channels * resolution ** 2, opts["box_representation"])
    model = FasterRCNN(fpn, min_size=opts["min_size"],
                       max_size=opts["max_size"], rpn_anchor_generator=anchors,
                       rpn_pre_nms_top_n_train=train_n, rpn_pre_nms_top_n_test=test_n,
                       rpn_post_nms_top_n_train=train_n, rpn_post_nms_top_n_test=test_n,
                       box_batch_size_per_image=opts["rois_per_image"], box_head=box_head,
                       box_predictor=FastRCNNPredictor(opts["box_representation"],
                                                       num_classes + 1))
    model.config = {"num_classes": num_classes, "backbone": backbone, **opts}
    return model


def _images(samples: Sequence[Sample], device: torch.device) -> list[Tensor]:
    """RGB of each sample as float ``(3, H, W)`` in [0, 1] on ``device``."""
    return [s["rgb"].to(device).float() / 255 for s in samples]


def detector_losses(model: FasterRCNN, samples: Sequence[Sample]) -> dict[str, Tensor]:
    """torchvision's four Faster R-CNN losses (RPN and box head) on RGB samples."""
    device = model_device(model)
    targets = [{"boxes": s["target"]["boxes"].float().to(device),
                "labels": s["target"]["labels"].to(device)} for s in samples]
    return model(_images(samples, device), targets)


def train_detector(model: FasterRCNN, dataset: Dataset[Sample], epochs: int, lr: float,
                   batch_size: int, seed: int, optimizer: str = "sgd", momentum: float = 0.9,
                   weight_decay: float = 1e-4, warmup_steps: int = 100,
                   lr_step_steps: int | None = None, lr_gamma: float = 0.1,
                   num_workers: int = 0, progress: bool = True) -> list[float]:
    """Train the detector on ``dataset``'s RGB, boxes and labels; the per-epoch mean loss.

    ``optimizer``: ``"sgd"`` with ``momentum`` (Ren et al. 2015) or ``"adamw"``. The rate
    rises linearly over ``warmup_steps`` steps (torchvision's and Detectron's recipes; it
    keeps a random start from diverging) and is multiplied by ``lr_gamma`` every
    ``lr_step_steps`` steps (``None``: never), the schedule of :mod:`oognet.optim`, so
    that the detector can train with OOGNet's own recipe. Data order and the transform's
    random draws follow ``seed``.
    """
    if epochs < 1 or batch_size < 1 or lr <= 0:
        raise ValueError(f"need epochs >= 1, batch_size >= 1, lr > 0; got {epochs}, "
                         f"{batch_size}, {lr}")
    if optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {optimizer!r}")
    torch.manual_seed(seed)
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, collate_fn=collate,
                        num_workers=num_workers, generator=torch.Generator().manual_seed(seed))
    opt, schedule = optimizer_and_schedule(
        [p for p in model.parameters() if p.requires_grad], optimizer, lr, momentum,
        weight_decay, warmup_steps, lr_step_steps, lr_gamma)
    return fit_epochs(model, loader, lambda batch: sum(detector_losses(model, batch).values()),
                      opt, epochs, "Faster R-CNN", progress, schedule)


def detect(model: FasterRCNN, samples: Sequence[Sample]) -> list[dict[str, Tensor]]:
    """Detections per sample: ``boxes`` ``(D, 4)`` x1y1x2y2 px of the stored image,
    ``labels`` ``(D,)`` in 1..K, ``scores`` ``(D,)``; on CPU."""
    model.eval()
    with torch.no_grad():
        out = model(_images(samples, model_device(model)))
    return [{k: v.cpu() for k, v in d.items()} for d in out]


__all__ = ["DETECTOR_PROFILES", "detect", "detector_losses", "faster_rcnn",
           "resnet_fpn", "train_detector"]
