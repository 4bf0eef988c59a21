"""OOGNet, the Overlapping Object Grasping Network (thesis 4.3.4, 4.4, Fig. 4.5), wired from
torchvision's detection parts in the detection convention.

Shapes: ``N`` images, ``R`` objects of an image, ``G`` grasps of an image, ``K`` classes.

``model(rgb, depth, targets)`` takes lists of ``N`` RGB and 3-channel depth images ``(3, H, W)``
(uint8 in 0-255 as the dataset gives them, or float in 0-1) and, in training, a list of target
dicts: ``boxes`` ``(R, 4)`` x1y1x2y2 px, ``labels`` ``(R,)`` in ``1..K``, ``grasps`` ``(G, 5)``
``(x, y, w, h, θ)`` px/rad and ``grasp_object`` ``(G,)`` the index of each grasp's box (the keys
of :mod:`oognet.data.dataset`). Training returns a dict of losses (RPN: ``loss_objectness``,
``loss_rpn_box_reg``; eq. 4.8: ``loss_classifier``, ``loss_box_reg``, ``loss_grasp``); eval
returns per image ``boxes`` ``(R, 4)``, ``labels``, ``scores`` and ``grasps`` ``(R, 5)``, in the
input image's pixels. Inference alone is :meth:`OOGNet.detect` on merged images
(:func:`merge_rgbd`); it is TorchScript-compatible, the training path is not.

Two profiles share the method: ``"resnet101"`` (the thesis) and ``"resnet18"`` (the same split
of a smaller ResNet, small input, for CPU runs and tests); see :mod:`oognet.model.backbone`.
Their sizes are in ``configs/model/oognet_profile/`` (:mod:`oognet.model.profiles`).
"""

from __future__ import annotations

import copy
import os
from typing import Any

import torch
from torch import Tensor, nn
from torch.autograd.profiler import record_function
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.rpn import RegionProposalNetwork
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops import FrozenBatchNorm2d

from oognet.model.backbone import TwoStreamBackbone, build_backbone
from oognet.model.heads import (
    CellGraspHead,
    GraspHead,
    OOGNetRoIHeads,
    RoIBoxHead,
    RoIResNetHead,
    init_new_layers_,
    roi_pool,
)
from oognet.model.postprocess import resize_grasps
from oognet.model.profiles import profile_names, profile_sizes
from oognet.model.rpn import oognet_rpn
from oognet.model.targets import DEFAULT_ANGLE_BINS, GraspCoder, TargetStats

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
NORM_LAYERS = {"frozen_bn": FrozenBatchNorm2d, "bn": nn.BatchNorm2d}
BOX_HEADS = ("mlp", "resnet")  # see oognet.model.heads
# 4.4.2: 5·k outputs | one grasp (ablation) | one grasp per cell of the 7×7 map (ablation)
GRASP_OUTPUTS = ("per_class", "agnostic", "cells")
TARGET_KEYS = ("boxes", "labels", "grasps", "grasp_object")

def merge_rgbd(rgb: Tensor, depth: Tensor) -> Tensor:
    """One RGB and one 3-channel depth image ``(3, H, W)`` -> float ``(6, H, W)`` in 0-1 (uint8
    input is divided by 255, float input is taken as 0-1 already)."""
    x = torch.cat([rgb, depth])
    return x.float() / 255 if x.dtype == torch.uint8 else x.float()


class OOGNet(nn.Module):
    """Two-stream backbone -> RPN -> ROI heads (class, box, grasp); see the module docstring.

    ``config`` is the factory's resolved arguments; :func:`oognet.model.export.save_oognet`
    stores it so that :func:`oognet.model.export.load_oognet` can rebuild the model.
    """

    def __init__(self, backbone: TwoStreamBackbone, rpn: RegionProposalNetwork,
                 roi_heads: OOGNetRoIHeads, transform: GeneralizedRCNNTransform,
                 config: dict[str, Any] | None = None) -> None:
        super().__init__()
        for name, part, kind in (("backbone", backbone, TwoStreamBackbone),
                                 ("rpn", rpn, RegionProposalNetwork),
                                 ("roi_heads", roi_heads, OOGNetRoIHeads),
                                 ("transform", transform, GeneralizedRCNNTransform)):
            if not isinstance(part, kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {type(part).__name__}")
        self.backbone = backbone
        self.rpn = rpn
        self.roi_heads = roi_heads
        self.transform = transform
        self.config = dict(config or {})

    def set_target_stats(self, stats: TargetStats) -> None:
        """Normalisation statistics of the regression targets (4.4.3), kept in buffers."""
        self.roi_heads.set_target_stats(stats)

    @staticmethod
    def _merge_inputs(rgb: list[Tensor], depth: list[Tensor]) -> list[Tensor]:
        """Validate and stack each RGB and depth image into one float ``(6, H, W)`` in 0-1."""
        if not isinstance(rgb, list | tuple) or not isinstance(depth, list | tuple):
            raise TypeError(f"rgb and depth must be lists of (3, H, W) tensors, got "
                            f"{type(rgb).__name__} and {type(depth).__name__}")
        if len(rgb) != len(depth) or not rgb:
            raise ValueError(f"need as many depth as RGB images (>= 1), got {len(rgb)} RGB and "
                             f"{len(depth)} depth")
        merged = []
        for i, (c, d) in enumerate(zip(rgb, depth, strict=True)):
            if not isinstance(c, Tensor) or not isinstance(d, Tensor):
                raise TypeError(f"image {i}: rgb and depth must be tensors")
            if c.ndim != 3 or c.shape[0] != 3 or c.shape != d.shape:
                raise ValueError(f"image {i}: rgb and depth must both be (3, H, W), got "
                                 f"{tuple(c.shape)} and {tuple(d.shape)}")
            merged.append(merge_rgbd(c, d))
        return merged

    @staticmethod
    def _check_targets(targets: list[dict[str, Tensor]], n: int) -> None:
        if not isinstance(targets, list | tuple) or len(targets) != n:
            raise ValueError(f"targets must be a list of {n} dicts, one per image")
        for i, t in enumerate(targets):
            missing = [k for k in TARGET_KEYS if k not in t]
            if missing:
                raise ValueError(f"target {i} lacks {missing}; needs {TARGET_KEYS}")
            if t["grasps"].ndim != 2 or t["grasps"].shape[1] != 5:
                raise ValueError(f"target {i}: grasps must be (G, 5), got "
                                 f"{tuple(t['grasps'].shape)}")
            if t["grasp_object"].shape != t["grasps"].shape[:1]:
                raise ValueError(f"target {i}: grasp_object must be (G,) like grasps")

    @torch.jit.unused  # a scripted model runs detect(); see oognet.model.export
    def forward(self, rgb: list[Tensor], depth: list[Tensor],
                targets: list[dict[str, Tensor]] | None = None,
                ) -> dict[str, Tensor] | list[dict[str, Tensor]]:
        images = self._merge_inputs(rgb, depth)
        if self.training and targets is None:
            raise ValueError("targets are required in training mode")
        if targets is not None:
            self._check_targets(targets, len(images))
        if not self.training:
            return self.detect(images)  # targets, if given, are checked and not used
        original_sizes = [(int(x.shape[1]), int(x.shape[2])) for x in images]
        targets = [{**t, "boxes": t["boxes"].float(), "grasps": t["grasps"].float()}
                   for t in targets]
        batch, targets = self.transform(images, targets)
        for t, old, new in zip(targets, original_sizes, batch.image_sizes, strict=True):
            t["grasps"] = resize_grasps(t["grasps"], old, new)
        features = self.backbone(batch.tensors)
        proposals, rpn_losses = self.rpn(batch, features, targets)
        _, roi_losses = self.roi_heads(features, proposals, batch.image_sizes, targets)
        return {**rpn_losses, **roi_losses}

    @torch.jit.export
    def detect(self, images: list[Tensor]) -> list[dict[str, Tensor]]:
        """Inference (eval mode) on merged images ``(6, H, W)`` float in 0-1 (:func:`merge_rgbd`):
        per image ``boxes`` ``(R, 4)``, ``labels``, ``scores`` and ``grasps`` ``(R, 5)`` in the
        input image's pixels. The entry point of the exported program."""
        if self.training:
            raise RuntimeError("detect() needs eval mode: call model.eval() first")
        original_sizes: list[tuple[int, int]] = [(x.shape[1], x.shape[2]) for x in images]
        with record_function("oognet.transform"):
            batch, _ = self.transform(images)
        with record_function("oognet.backbone"):
            features = self.backbone(batch.tensors)
        with record_function("oognet.rpn"):
            proposals, _ = self.rpn(batch, features)
        detections, _ = self.roi_heads(features, proposals, batch.image_sizes)
        with record_function("oognet.postprocess"):
            detections = self.transform.postprocess(detections, batch.image_sizes,
                                                    original_sizes)
            for i, det in enumerate(detections):
                det["grasps"] = resize_grasps(det["grasps"], batch.image_sizes[i],
                                              original_sizes[i])
        return detections


def oognet(num_classes: int, backbone: str = "resnet101",
           weights_path: str | os.PathLike[str] | None = None, pretrained: bool = True,
           angle_encoding: str = "angle", norm: str | None = None,
           class_names: list[str] | None = None, box_weight: float = 1.0,
           grasp_weight: float = 1.0, box_head: str = "mlp", grasp_target: str = "nearest",
           grasp_output: str = "per_class", angle_bins: int = DEFAULT_ANGLE_BINS,
           **overrides: Any) -> OOGNet:
    """Build OOGNet for ``num_classes`` object classes (background excluded).

    Parameters
    ----------
    num_classes : int
        Object classes ``K``, background excluded.
    backbone : str
        ``"resnet101"`` (thesis) or ``"resnet18"`` (CPU profile): the ResNet of both streams
        and of the grasp trunk, and the profile whose sizes are the defaults of ``overrides``
        (:func:`oognet.model.profiles.profile_sizes`).
    weights_path : str or PathLike, optional
        torchvision's ImageNet state dict of that ResNet, loaded into both streams and the
        grasp trunk (:func:`oognet.model.backbone.load_resnet`). New layers start from
        N(0, 0.02) (4.6.2).
    pretrained : bool
        ``False`` starts from random weights, explicitly.
    angle_encoding : str
        ``"angle"`` (5 codes, thesis), ``"cos_sin"`` (6 codes, ablation) or ``"bins"``
        (``angle_bins`` orientation bins with an offset each, ablation; see
        :mod:`oognet.model.targets`).
    norm : str, optional
        ``"frozen_bn"`` (default with pretrained weights) or ``"bn"`` (default without).
    class_names : list of str, optional
        Names of the labels ``1..K``, stored in ``config``.
    box_weight, grasp_weight : float
        λ and λ' of eq. 4.8 (1 in the thesis; 0 switches a term off for ablations).
    box_head : str
        ``"mlp"`` (reduced ROI + two-layer MLP, default) or ``"resnet"`` (a copy of the grasp
        trunk; ablation), see :mod:`oognet.model.heads`.
    grasp_target : str
        Which of an object's rectangles a ROI regresses: ``"nearest"`` (default) or ``"best"``
        (ablation), see :mod:`oognet.model.targets`.
    grasp_output : str
        ``"per_class"`` (5·k outputs, one grasp per class, 4.4.2; default), ``"agnostic"`` (5
        outputs shared by all classes; ablation, :class:`GraspHead`) or ``"cells"`` (a quality
        and a grasp per cell of the trunk's 7×7 map, the best cell's grasp kept; ablation,
        :class:`CellGraspHead`).
    angle_bins : int
        Orientation bins of ``angle_encoding="bins"``.
    **overrides
        Replace sizes of the profile (e.g. ``min_size=96``, or ``stream_stride=4``: streams
        ending at stride 4, an ablation, see :mod:`oognet.model.backbone`).

    Returns
    -------
    OOGNet
        In training mode; ``config`` holds the resolved arguments (the weights aside), from
        which :func:`oognet.model.export.load_oognet` rebuilds it.
    """
    if not isinstance(num_classes, int) or num_classes < 1:
        raise ValueError(f"num_classes must be a positive int, got {num_classes!r}")
    if backbone not in profile_names():
        raise ValueError(f"backbone must be one of {profile_names()}, got {backbone!r}")
    sizes = profile_sizes(backbone)
    unknown = set(overrides) - set(sizes)
    if unknown:
        raise ValueError(f"unknown oognet options {sorted(unknown)}; allowed: {sorted(sizes)}")
    norm = norm or ("frozen_bn" if pretrained else "bn")
    if norm not in NORM_LAYERS:
        raise ValueError(f"norm must be one of {tuple(NORM_LAYERS)}, got {norm!r}")
    for name, weight in (("box_weight", box_weight), ("grasp_weight", grasp_weight)):
        if not isinstance(weight, int | float) or weight < 0:
            raise ValueError(f"{name} (λ/λ' of eq. 4.8) must be a number >= 0, got {weight!r}")
    if box_head not in BOX_HEADS:
        raise ValueError(f"box_head must be one of {BOX_HEADS}, got {box_head!r}")
    if grasp_output not in GRASP_OUTPUTS:
        raise ValueError(f"grasp_output must be one of {GRASP_OUTPUTS}, got {grasp_output!r}")
    if class_names is not None and len(class_names) != num_classes:
        raise ValueError(f"class_names has {len(class_names)} names for {num_classes} classes")
    opts = {**sizes, **{k: tuple(v) if isinstance(v, list) else v
                        for k, v in overrides.items()}}

    streams, trunk, trunk_channels = build_backbone(backbone, weights_path, pretrained,
                                                    NORM_LAYERS[norm], opts["stream_stride"])
    rpn = oognet_rpn(streams.out_channels, anchor_sizes=tuple(opts["anchor_sizes"]),
                     post_nms_top_n=dict(zip(("training", "testing"),
                                             opts["rpn_post_nms_top_n"], strict=True)))
    coder = GraspCoder(angle_encoding, angle_bins)
    # The resnet head is the grasp trunk's twin, with its (ImageNet or ResNet-default) start.
    roi_box_head = (RoIBoxHead(streams.out_channels, opts["box_reduced_channels"],
                               opts["box_representation"]) if box_head == "mlp"
                    else RoIResNetHead(copy.deepcopy(trunk), trunk_channels))
    box_predictor = FastRCNNPredictor(roi_box_head.out_channels, num_classes + 1)
    hidden = tuple(opts["grasp_hidden"])
    grasp_head = (CellGraspHead(trunk, trunk_channels, coder.code_size, hidden)
                  if grasp_output == "cells" else
                  GraspHead(trunk, trunk_channels, num_classes if grasp_output == "per_class"
                            else 1, coder.code_size, hidden))
    mlp_head = (roi_box_head,) if box_head == "mlp" else ()  # a resnet head keeps its start
    for new in (rpn.head, *mlp_head, box_predictor, grasp_head.fc):
        init_new_layers_(new)
    roi_heads = OOGNetRoIHeads(roi_pool(), roi_box_head, box_predictor, grasp_head, coder,
                               batch_size_per_image=opts["rois_per_image"],
                               detections_per_img=opts["detections_per_image"],
                               box_weight=float(box_weight), grasp_weight=float(grasp_weight),
                               grasp_target=grasp_target)
    # Both streams take ImageNet-normalised input; the depth stream's grey-as-RGB image too.
    transform = GeneralizedRCNNTransform(opts["min_size"], opts["max_size"],
                                         [*IMAGENET_MEAN, *IMAGENET_MEAN],
                                         [*IMAGENET_STD, *IMAGENET_STD])
    config = {"num_classes": num_classes, "backbone": backbone, "angle_encoding": angle_encoding,
              "norm": norm, "class_names": None if class_names is None else list(class_names),
              "box_weight": float(box_weight), "grasp_weight": float(grasp_weight),
              "box_head": box_head, "grasp_target": grasp_target, "grasp_output": grasp_output,
              "angle_bins": angle_bins, **opts}
    return OOGNet(streams, rpn, roi_heads, transform, config)
