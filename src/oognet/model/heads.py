"""OOGNet's ROI branches (thesis 4.4.2, Fig. 4.5): classification and class-specific box
regression as in Fast R-CNN, and the grasp branch; wired in :class:`OOGNetRoIHeads`.

Shapes: ``N`` images, ``R`` ROIs, ``K`` object classes (+1 background), ``C`` channels of the
merged map (1024 / 256), ``D`` grasp code size, ``T`` grasp trunk output channels (2048 / 512).

Size of the class/box head: Fast R-CNN's VGG head flattens the pooled map into a 4096-unit
FC layer; on a 14×14×1024 ROI that single layer would hold 822 M weights, far more than the
rest of OOGNet. The head therefore first reduces the ROI with a 1×1 conv to 256 channels and
a 2×2 max pool to 7×7, then uses torchvision's two-layer MLP (``TwoMLPHead``, 1024 units) as
Faster R-CNN with FPN does: about 14 M parameters for ResNet-101. The grasp branch keeps the
thesis' full ResNet deep end; the box head's reduction changes neither the RPN nor the grasp
branch nor the loss.

An alternative class/box head, :class:`RoIResNetHead` (``box_head="resnet"``), gives the class
and box branches their own copy of the grasp branch's ResNet deep end, as the ResNet
Faster R-CNN of He et al. (2016) runs ``conv5`` per ROI: a deep head at the cost of running
that trunk on every sampled ROI. Both fit the thesis' words, "the object classifier and
bounding box regressor branches are similar to that of Fast R-CNN in structure" (4.4), which
fix neither their depth nor their width; ``mlp`` is the default, ``resnet`` an ablation.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.autograd.profiler import record_function
from torchvision.models.detection.faster_rcnn import TwoMLPHead
from torchvision.models.detection.roi_heads import RoIHeads
from torchvision.ops import MultiScaleRoIAlign

from oognet.model.loss import cell_grasp_loss, detection_roi_loss, oognet_roi_loss
from oognet.model.postprocess import best_cell_codes, cell_grasp_codes, select_class_grasps
from oognet.model.targets import (
    GRASP_TARGETS,
    GraspCoder,
    TargetStats,
    best_grasp_codes,
    cell_grasp_targets,
    nearest_grasps,
    object_grasp_mask,
)

ROI_SIZE = 14  # 4.4.2: pooled ROI of 14×14
NEW_LAYER_STD = 0.02  # 4.6.2: new layers from N(0, 0.02)

# Fast R-CNN's box-code standard deviations (torchvision's weights 10, 10, 5, 5): the
# normalisation in force until statistics from a training set are set.
DEFAULT_BOX_STD = (0.1, 0.1, 0.2, 0.2)


def init_new_layers_(module: nn.Module, std: float = NEW_LAYER_STD) -> None:
    """Initialise every conv and linear layer of ``module`` from N(0, std), biases 0 (4.6.2)."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d | nn.Linear):
            nn.init.normal_(m.weight, std=std)
            if m.bias is not None:
                nn.init.zeros_(m.bias)


def roi_pool(roi_size: int = ROI_SIZE) -> MultiScaleRoIAlign:
    """ROI pooling of proposals on the single merged map to ``roi_size``² (4.4.2). RoIAlign
    (bilinear, no quantisation) is used in place of the max-pooling RoIPool of Fast R-CNN."""
    return MultiScaleRoIAlign(featmap_names=["0"], output_size=roi_size, sampling_ratio=2)


class RoIBoxHead(nn.Sequential):
    """Shared features of the class and box branches: ``(R, C, 14, 14)`` -> ``(R, rep)``.

    1×1 conv to ``reduced_channels`` + ReLU, 2×2 max pool, then ``TwoMLPHead`` (see module).
    """

    def __init__(self, in_channels: int, reduced_channels: int = 256,
                 representation_size: int = 1024, roi_size: int = ROI_SIZE) -> None:
        if roi_size % 2:
            raise ValueError(f"roi_size must be even (2×2 pool), got {roi_size}")
        super().__init__(
            nn.Conv2d(in_channels, reduced_channels, kernel_size=1), nn.ReLU(inplace=True),
            nn.MaxPool2d(2),
            TwoMLPHead(reduced_channels * (roi_size // 2) ** 2, representation_size))
        self.out_channels = representation_size

    def reduce_map(self, feature_map: Tensor) -> Tensor:
        """The 1×1 reduction without its bias on the whole map ``(N, C, h, w)`` ->
        ``(N, reduced, h, w)``: the first half of :meth:`from_reduced`'s path (see there)."""
        return nn.functional.conv2d(feature_map, self[0].weight)

    def from_reduced(self, pooled: Tensor) -> Tensor:
        """``(R, reduced, 14, 14)`` ROIs pooled from :meth:`reduce_map`'s map -> ``(R, rep)``.

        RoIAlign is linear in the map (each bin a weighted sum of map cells, weights summing
        to 1, or 0 for samples outside the map), and so is the bias-free 1×1 conv: pooling
        the reduced map and adding the bias after equals reducing every pooled ROI, up to
        float rounding, at the cost of one reduction of the map instead of one per ROI and
        a pooling of ``reduced`` channels instead of ``C``. The 2×2 max pool commutes with
        adding a per-channel bias and with ReLU (monotone), so it comes first and the other
        two run on a quarter of the cells. The pool reads the ROIs channels_last, where the
        CPU kernel is several times faster than on RoIAlign's NCHW output (same values).
        """
        x = self[2](pooled.contiguous(memory_format=torch.channels_last))
        bias = self[0].bias
        if bias is not None:
            x = x + bias.reshape(1, -1, 1, 1)
        return self[3](torch.relu(x))


class RoIResNetHead(nn.Sequential):
    """Class/box features from a ResNet deep end (``box_head="resnet"``, see module):
    ``(R, C, 14, 14)`` -> trunk ``(R, T, 7, 7)`` -> average pool -> ``(R, T)``."""

    def __init__(self, trunk: nn.Module, trunk_channels: int) -> None:
        super().__init__(trunk, nn.AdaptiveAvgPool2d(1), nn.Flatten(1))
        self.out_channels = trunk_channels


class GraspHead(nn.Module):
    """The grasp branch (4.4.2): ResNet deep end -> average pool -> 3 FC layers, ReLU and
    dropout after all but the last -> ``D·K`` codes, one grasp per object class.

    ``(R, C, 14, 14)`` -> trunk ``(R, T, 7, 7)`` -> ``(R, D·K)``. ``num_classes`` is the number
    of grasp blocks: the K object classes (4.4.2), or 1 for one class-agnostic grasp
    (``grasp_output="agnostic"``, ablation: every foreground ROI trains the same output).
    """

    def __init__(self, trunk: nn.Module, trunk_channels: int, num_classes: int, code_size: int,
                 hidden: tuple[int, int] = (1024, 1024), dropout: float = 0.5) -> None:
        # 4.4.2 gives neither the FC widths nor the dropout rate: 0.5 as in Fast R-CNN's head.
        super().__init__()
        self.trunk = trunk
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.fc = nn.Sequential(
            nn.Linear(trunk_channels, hidden[0]), nn.ReLU(inplace=True), nn.Dropout(dropout),
            nn.Linear(hidden[0], hidden[1]), nn.ReLU(inplace=True), nn.Dropout(dropout),
            nn.Linear(hidden[1], code_size * num_classes))
        self.num_classes = num_classes
        self.code_size = code_size

    def forward(self, rois: Tensor) -> Tensor:
        return self.fc(torch.flatten(self.pool(self.trunk(rois)), 1))


class CellGraspHead(nn.Module):
    """The grasp branch with its three FC layers applied to every cell of the trunk's 7×7 map
    instead of the pooled vector (1×1 convs; ``grasp_output="cells"``, an ablation): per cell a
    quality logit and one grasp code, and at inference the grasp of the best cell, as GR-ConvNet
    keeps the best pixel of its maps. Average pooling leaves one vector per ROI to regress one
    grasp from; here the cell under a rectangle regresses it (see
    :func:`oognet.model.targets.cell_grasp_targets`). One grasp for all classes, as ``agnostic``.

    ``(R, C, 14, 14)`` -> trunk ``(R, T, 7, 7)`` -> ``(R, 1 + D, 7, 7)``, read by
    :func:`oognet.model.postprocess.cell_grasp_codes`.
    """

    def __init__(self, trunk: nn.Module, trunk_channels: int, code_size: int,
                 hidden: tuple[int, int] = (1024, 1024), dropout: float = 0.5) -> None:
        super().__init__()
        self.trunk = trunk
        self.fc = nn.Sequential(
            nn.Conv2d(trunk_channels, hidden[0], 1), nn.ReLU(inplace=True), nn.Dropout(dropout),
            nn.Conv2d(hidden[0], hidden[1], 1), nn.ReLU(inplace=True), nn.Dropout(dropout),
            nn.Conv2d(hidden[1], 1 + code_size, 1))
        self.num_classes = 1
        self.code_size = code_size

    def forward(self, rois: Tensor) -> Tensor:
        return self.fc(self.trunk(rois))


class GraspDecoder(nn.Module):
    """:meth:`GraspCoder.decode` as a module: codes ``(R, D)`` and ROIs ``(R, 4)`` -> grasps
    ``(R, 5)`` px/rad.

    TorchScript cannot compile :class:`GraspCoder` (its constructor validates with Python-only
    constructs), so when the model is scripted (:func:`oognet.model.export.export_oognet`) this
    module turns itself into a trace of ``decode``. The trace is exact for any ``R``: decoding is
    straight-line tensor arithmetic, and the one branch (the angle encoding) is fixed per model.
    """

    def __init__(self, coder: GraspCoder) -> None:
        super().__init__()
        self.coder = coder

    def forward(self, codes: Tensor, rois: Tensor) -> Tensor:
        return self.coder.decode(codes, rois)

    def __prepare_scriptable__(self) -> nn.Module:
        codes = torch.zeros(2, self.coder.code_size)
        rois = torch.tensor([[0.0, 0.0, 8.0, 8.0], [2.0, 1.0, 10.0, 6.0]])
        return torch.jit.trace(self, (codes, rois))


class OOGNetRoIHeads(RoIHeads):
    """torchvision's ``RoIHeads`` (proposal sampling, box coding, NMS) with the grasp branch
    and the loss of eq. 4.8.

    The grasp branch runs only on foreground ROIs whose object has a grasp in training (its
    loss is zero elsewhere, eq. 4.8) and only on the detections left after NMS at inference,
    where the predicted class's grasp (or, with a :class:`CellGraspHead`, the best cell's grasp)
    is decoded relative to the detected box.

    Normalisation statistics of the box and grasp codes (4.4.3) are buffers (``box_mean``,
    ``box_std``, ``grasp_mean``, ``grasp_std``), so checkpoints carry them; set them with
    :meth:`set_target_stats` from :func:`oognet.model.targets.fit_target_stats`.

    Inference is TorchScript-compatible; the training losses are not, and a scripted model
    leaves them out.
    """

    def __init__(self, box_roi_pool: nn.Module, box_head: nn.Module, box_predictor: nn.Module,
                 grasp_head: GraspHead | CellGraspHead, grasp_coder: GraspCoder | None = None,
                 fg_iou_thresh: float = 0.5, bg_iou_thresh: float = 0.5,
                 batch_size_per_image: int = 128, positive_fraction: float = 0.25,
                 score_thresh: float = 0.05, nms_thresh: float = 0.5,
                 detections_per_img: int = 100, box_weight: float = 1.0,
                 grasp_weight: float = 1.0, grasp_target: str = "nearest") -> None:
        # Box codes without torchvision's fixed weights: normalisation is by the buffers.
        super().__init__(box_roi_pool, box_head, box_predictor, fg_iou_thresh, bg_iou_thresh,
                         batch_size_per_image, positive_fraction, (1.0, 1.0, 1.0, 1.0),
                         score_thresh, nms_thresh, detections_per_img)
        if not isinstance(grasp_head, GraspHead | CellGraspHead):
            raise TypeError(f"grasp_head must be a GraspHead or CellGraspHead, got "
                            f"{type(grasp_head).__name__}")
        self.grasp_coder = grasp_coder or GraspCoder()
        if grasp_head.code_size != self.grasp_coder.code_size:
            raise ValueError(f"grasp_head outputs {grasp_head.code_size} codes per class but the "
                             f"{self.grasp_coder.angle_encoding!r} coder has "
                             f"{self.grasp_coder.code_size}")
        self.grasp_head = grasp_head
        self.grasp_decoder = GraspDecoder(self.grasp_coder)
        self.box_weight = box_weight
        self.grasp_weight = grasp_weight
        # Inference: reduce the map before pooling the proposals (RoIBoxHead.from_reduced,
        # same outputs up to float rounding); set by oognet.model.inference.
        self.pool_reduced = False
        if grasp_target not in GRASP_TARGETS:
            raise ValueError(f"grasp_target must be one of {GRASP_TARGETS}, got {grasp_target!r}")
        self.grasp_target = grasp_target  # which rectangle a ROI regresses (oognet.model.targets)
        self.cell_output = isinstance(grasp_head, CellGraspHead)
        if self.cell_output and grasp_target != "nearest":
            raise ValueError(f"the cell grasp output has a target per cell (nearest its centre); "
                             f"grasp_target={grasp_target!r} applies to one grasp per ROI")
        d = self.grasp_coder.code_size
        self.register_buffer("box_mean", torch.zeros(4))
        self.register_buffer("box_std", torch.tensor(DEFAULT_BOX_STD))
        self.register_buffer("grasp_mean", torch.zeros(d))
        self.register_buffer("grasp_std", torch.tensor([*DEFAULT_BOX_STD, *[1.0] * (d - 4)]))

    def set_target_stats(self, stats: TargetStats) -> None:
        """Copy fitted normalisation statistics into the buffers."""
        for name in ("box_mean", "box_std", "grasp_mean", "grasp_std"):
            value, buf = getattr(stats, name), getattr(self, name)
            if value.shape != buf.shape:
                raise ValueError(f"{name} must have shape {tuple(buf.shape)}, "
                                 f"got {tuple(value.shape)}")
            buf.copy_(value)

    def angle_period(self) -> float | None:
        """The period π of θ in normalised units (π / std_θ); None for cos/sin codes."""
        period = self.grasp_coder.angle_period
        return None if period is None else period / float(self.grasp_std[4])

    def forward(self, features: dict[str, Tensor], proposals: list[Tensor],
                image_shapes: list[tuple[int, int]],
                targets: list[dict[str, Tensor]] | None = None,
                ) -> tuple[list[dict[str, Tensor]], dict[str, Tensor]]:
        if self.training:
            # Training is eager only; TorchScript leaves this branch out (inference export).
            if not torch.jit.is_scripting():
                if targets is None:
                    raise ValueError("targets are required in training mode")
                return [], self._losses(features, proposals, image_shapes, targets)
            raise RuntimeError("a scripted OOGNet runs inference only")
        no_losses: dict[str, Tensor] = {}
        return self._detect(features, proposals, image_shapes), no_losses

    def _grasp_candidates(self, rois: Tensor, objects: Tensor, target: dict[str, Tensor],
                          ) -> tuple[Tensor, Tensor, Tensor]:
        """Foreground ROIs ``rois`` ``(F0, 4)`` matched to ``objects`` ``(F0,)`` -> the indices
        ``(F,)`` of those whose object has a grasp, their candidate target grasps ``(F, G, 5)``
        and which candidates are the object's ``(F, G)``: the nearest one (``G = 1``), or every
        rectangle of the image with the object's marked (``"best"``)."""
        grasps, grasp_object = target["grasps"], target["grasp_object"]
        if self.grasp_target == "nearest":
            nearest, valid = nearest_grasps(rois, objects, grasps, grasp_object)
            keep = torch.nonzero(valid).squeeze(1)
            return keep, nearest[keep, None], valid[keep, None]
        mask = object_grasp_mask(objects, grasp_object)
        keep = torch.nonzero(mask.any(dim=1)).squeeze(1)
        candidates = grasps.to(rois.dtype)[None].expand(keep.shape[0], -1, -1)
        return keep, candidates, mask[keep]

    def _losses(self, features: dict[str, Tensor], proposals: list[Tensor],
                image_shapes: list[tuple[int, int]],
                targets: list[dict[str, Tensor]]) -> dict[str, Tensor]:
        proposals, matched_idxs, labels, box_targets = self.select_training_samples(
            proposals, targets)
        pooled = self.box_roi_pool(features, proposals, image_shapes)  # (R, C, 14, 14)
        class_logits, box_regression = self.box_predictor(self.box_head(pooled))
        box_targets = (torch.cat(box_targets) - self.box_mean) / self.box_std
        all_labels = torch.cat(labels)
        if self.cell_output:
            return {**detection_roi_loss(class_logits, box_regression, all_labels, box_targets,
                                         self.box_weight),
                    "loss_grasp": self._cell_grasp_loss(pooled, proposals, matched_idxs, labels,
                                                        targets) / all_labels.shape[0]}
        d = self.grasp_coder.code_size
        grasp_rois, candidates, masks, offset = [], [], [], 0
        for rois, objects, lab, t in zip(proposals, matched_idxs, labels, targets, strict=True):
            fg = torch.nonzero(lab >= 1).squeeze(1)
            keep, cand, mask = self._grasp_candidates(rois[fg], objects[fg], t)
            f, g = mask.shape
            codes = self.grasp_coder.encode(cand.reshape(-1, 5),
                                            rois[fg[keep]].repeat_interleave(g, dim=0))
            candidates.append((codes.reshape(f, g, d) - self.grasp_mean) / self.grasp_std)
            masks.append(mask)
            grasp_rois.append(fg[keep] + offset)
            offset += rois.shape[0]
        idx = torch.cat(grasp_rois)
        grasp_regression = (self.grasp_head(pooled[idx]) if idx.numel()
                            else pooled.new_zeros((0, d * self.grasp_head.num_classes)))
        # The target of each ROI among its candidates, judged by its own class's prediction.
        period = self.angle_period()
        preds = select_class_grasps(grasp_regression, all_labels[idx], d).split(
            [m.shape[0] for m in masks])
        bins = self.grasp_coder.angle_bins
        grasp_targets = torch.cat([best_grasp_codes(p, c, m, period, bins)
                                   for p, c, m in zip(preds, candidates, masks, strict=True)])
        return oognet_roi_loss(class_logits, box_regression, grasp_regression, all_labels,
                               box_targets, grasp_targets, idx, period,
                               self.box_weight, self.grasp_weight, bins)

    def _cell_grasp_loss(self, pooled: Tensor, proposals: list[Tensor],
                         matched_idxs: list[Tensor], labels: list[Tensor],
                         targets: list[dict[str, Tensor]]) -> Tensor:
        """λ' times the sum over ROIs of the cell output's L_grasp
        (:func:`oognet.model.loss.cell_grasp_loss`), on the foreground ROIs with at least one
        of their object's rectangles inside; ``pooled`` ``(R, C, 14, 14)`` all sampled ROIs."""
        rows, boxes, cands, offset = [], [], [], 0
        for rois, objects, lab, t in zip(proposals, matched_idxs, labels, targets, strict=True):
            fg = torch.nonzero(lab >= 1).squeeze(1)
            fg = fg[object_grasp_mask(objects[fg], t["grasp_object"]).any(dim=1)]
            rows.append(fg + offset)
            boxes.append(rois[fg])
            cands.append((objects[fg], t["grasps"], t["grasp_object"]))
            offset += rois.shape[0]
        idx = torch.cat(rows)
        if idx.numel() == 0:
            return pooled.new_zeros(())
        maps = self.grasp_head(pooled[idx])  # (F, 1 + D, S, S)
        quality, codes = cell_grasp_codes(maps, self.grasp_std[:2])
        s = maps.shape[-1]
        positives, grasp_targets = [], []
        for rois, (objects, grasps, grasp_object) in zip(boxes, cands, strict=True):
            index, positive = cell_grasp_targets(rois, objects, grasps, grasp_object, s)
            roi_of = torch.nonzero(positive)[:, 0]
            raw = self.grasp_coder.encode(grasps[index[positive]].to(rois.dtype), rois[roi_of])
            grasp_targets.append((raw - self.grasp_mean) / self.grasp_std)
            positives.append(positive)
        positive = torch.cat(positives)
        keep = positive.any(dim=1)  # a loose ROI may hold none of its object's centres
        if not bool(keep.any()):
            return pooled.new_zeros(())
        loss = cell_grasp_loss(quality[keep], codes[keep], torch.cat(grasp_targets),
                               positive[keep], self.angle_period(),
                               self.grasp_coder.angle_bins)
        return self.grasp_weight * loss.sum()

    def grasp_codes(self, features: dict[str, Tensor], boxes: list[Tensor],
                    image_shapes: list[tuple[int, int]], labels: list[Tensor]) -> Tensor:
        """The grasp branch on given boxes: normalised codes ``(R, D)`` (4.4.3) of every image's
        ``boxes`` ``(R_i, 4)`` (network-input pixels) in order, those of each box's class in
        ``labels`` ``(R_i,)`` (4.4.2), or the best cell's with the cell output. At inference
        the boxes are the detections; :mod:`oognet.model.grasp_probe` gives the true ones."""
        out = self.grasp_head(self.box_roi_pool(features, boxes, image_shapes))
        if self.cell_output:
            quality, cell_codes = cell_grasp_codes(out, self.grasp_std[:2])
            return best_cell_codes(quality, cell_codes)
        return select_class_grasps(out, torch.cat(labels), self.grasp_head.code_size)

    def _box_features(self, features: dict[str, Tensor], proposals: list[Tensor],
                      image_shapes: list[tuple[int, int]]) -> Tensor:
        """The class/box head's features ``(R, rep)`` of the proposals at inference: pooled
        ROIs through the head, or with ``pool_reduced`` (an :class:`RoIBoxHead` only) ROIs
        pooled from the reduced map (:meth:`RoIBoxHead.from_reduced`)."""
        if hasattr(self.box_head, "reduce_map") and self.pool_reduced:  # hasattr: static
            reduced = {"0": self.box_head.reduce_map(features["0"])}
            return self.box_head.from_reduced(self.box_roi_pool(reduced, proposals,
                                                                image_shapes))
        return self.box_head(self.box_roi_pool(features, proposals, image_shapes))

    def _detect(self, features: dict[str, Tensor], proposals: list[Tensor],
                image_shapes: list[tuple[int, int]]) -> list[dict[str, Tensor]]:
        with record_function("oognet.box_head"):
            class_logits, box_regression = self.box_predictor(
                self._box_features(features, proposals, image_shapes))
        # r may be 0 (no proposal left); c4 = 4 (K + 1)
        r, c4 = box_regression.shape[0], box_regression.shape[1]
        box_regression = (box_regression.reshape(r, c4 // 4, 4) * self.box_std
                          + self.box_mean).reshape(r, c4)
        with record_function("oognet.box_nms"):
            boxes, scores, labels = self.postprocess_detections(
                class_logits, box_regression, proposals, image_shapes)
        detections = torch.cat(boxes)
        with record_function("oognet.grasp_branch"):
            if detections.shape[0]:
                codes = self.grasp_codes(features, boxes, image_shapes, labels)
                grasps = self.grasp_decoder(codes * self.grasp_std + self.grasp_mean,
                                            detections)
            else:
                grasps = detections.new_zeros((0, 5))
        per_image = grasps.split([b.shape[0] for b in boxes])
        # Indexed loop, not zip(): TorchScript has no zip(strict=...).
        return [{"boxes": boxes[i], "labels": labels[i], "scores": scores[i],
                 "grasps": per_image[i]} for i in range(len(boxes))]
