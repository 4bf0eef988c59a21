"""FCGN, the Fully Convolutional Grasp detection Network with oriented anchor boxes (Zhou, Lan,
Zhang, Tian, Zhang, Zheng, "Fully Convolutional Grasp Detection Network with Oriented Anchor
Box", IROS 2018), reimplemented from the paper: the grasp half of the Faster R-CNN + FCGN
baselines of thesis Table 4.4 (4.7.3), on RGB or RGD input.

Shapes: ``N`` images of ``(H, W)`` input pixels, ``(Hf, Wf)`` the stride-16 feature map, ``k``
anchor angles, ``G`` grasps ``(x, y, w, h, θ)`` in pixels and radians (θ from +x towards +y, ``w``
the opening along θ, ``h`` the plate size; :mod:`oognet.metrics.rectangle`).

* **Input.** ``(N, 3, H, W)`` floats in [0, 1]: RGB, or RGD (red, green, depth; built by the
  caller; the thesis runs FCGN "equipped for 3 channel inputs" on both, 4.7.3). The
  model normalises inside with the ImageNet mean and std, whichever the modality, as the paper
  fine-tunes an ImageNet ResNet.
* **Feature extractor.** ``conv1`` .. ``layer3`` of a torchvision ResNet, stride 16: ResNet-50 or
  ResNet-101 (the paper's and Table 4.4's variants, 1024 channels) or ResNet-18 (this project's CPU
  profile, 256 channels).
* **Multi-grasp predictor.** A 3×3 convolution + ReLU (``head_channels`` wide; our choice), then
  two 1×1 convolutions giving, for each of the ``k`` oriented anchors of every cell, graspable /
  ungraspable logits (2-way softmax) and the 5 offsets below.
* **Oriented anchor boxes.** Cell ``(i, j)`` holds ``k`` squares of side ``s`` centred at
  ``((j + ½) W / Wf, (i + ½) H / Hf)`` with angles ``θ_a = −π/2 + (a + ½) π / k`` (``k = 3``:
  −60°, 0°, 60° as in the paper's Fig. 1c; ``k = 6``: ±15°, ±45°, ±75°). ``s`` is
  ``anchor_size`` pixels at ``anchor_reference_px`` pixels of the image's shorter side and scales
  with it (the paper: 54 px at 320 × 320).
* **Offsets** (the oriented-anchor encoding): ``t_x = (x − x_a) / s``, ``t_y = (y − y_a) / s``,
  ``t_w = log(w / s)``, ``t_h = log(h / s)`` and ``t_θ = wrap(θ − θ_a) / (π / k)``, the angle
  offset from the anchor's in units of the anchor spacing (our scaling, so that a matched angle
  gives ``|t_θ| ≤ ½``), ``wrap`` into [−π/2, π/2).
* **Matching** (the paper's angle matching instead of Jaccard matching), :func:`match_anchors`: a
  ground-truth rectangle is the positive of exactly one anchor, that of the cell containing its
  centre whose angle is nearest to θ modulo π (difference at most π / 2k). Where several rectangles
  fall on one anchor the one whose centre is nearest the cell centre is kept. Every other anchor is
  negative; there is no ignore band.
* **Loss**, :func:`fcgn_loss`: 2-way cross-entropy on the positives and, per image, the hardest
  negatives (highest loss), ``neg_pos_ratio`` = 3 per positive (the SSD convention) and at least
  ``min_negatives`` so that an image without grasps still trains "ungraspable"; plus smooth-L1
  (β = 1) on the 5 offsets of the positives; the training loss is ``loss_cls + loss_reg``, the
  latter already weighted by ``reg_weight``.
* **Decoding**, :meth:`FCGN.predict`: graspable probabilities, the ``pre_nms_top_k`` best above
  ``score_threshold``, decoded to input pixels, then greedy NMS (:func:`rotated_nms`) with the
  exact rotated Jaccard index of the rectangle metric (eq. 4.18, shapely polygons), not an
  axis-aligned approximation, at ``nms_iou``; at most ``detections_per_image`` are kept.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import shapely
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from oognet.metrics.rectangle import grasp_polygons
from oognet.model.backbone import load_resnet
from oognet.model.model import IMAGENET_MEAN, IMAGENET_STD
from oognet.model.targets import LOG_SIZE_CLIP, wrap_angle
from oognet.model.targets import angle_bin_centres as anchor_angles  # −π/2 + (a + ½) π / k

PAPER_ANCHOR_SIZE_PX = 54.0  # Zhou et al. 2018: anchor side at a 320 x 320 input
PAPER_INPUT_PX = 320.0
STRIDE = 16  # conv1 .. layer3 of a ResNet


@dataclass(frozen=True)
class _Extractor:
    channels: int  # output of layer3


EXTRACTORS: dict[str, _Extractor] = {
    "resnet18": _Extractor(256),
    "resnet50": _Extractor(1024),
    "resnet101": _Extractor(1024),
}


def oriented_anchors(feature_hw: tuple[int, int], image_hw: tuple[int, int], k: int,
                     size_px: float, device: torch.device | None = None) -> Tensor:
    """Oriented anchor boxes ``(Hf, Wf, k, 5)`` as grasps in input pixels (see module doc)."""
    (hf, wf), (h, w) = feature_hw, image_hw
    ys = (torch.arange(hf, dtype=torch.float32, device=device) + 0.5) * (h / hf)
    xs = (torch.arange(wf, dtype=torch.float32, device=device) + 0.5) * (w / wf)
    out = torch.empty(hf, wf, k, 5, device=device)
    out[..., 0] = xs[None, :, None]
    out[..., 1] = ys[:, None, None]
    out[..., 2:4] = size_px
    out[..., 4] = anchor_angles(k).to(device)
    return out


def encode(grasps: Tensor, anchors: Tensor, k: int) -> Tensor:
    """Offsets ``(…, 5)`` of grasps against the anchors they are matched to (module doc)."""
    s = anchors[..., 2]
    return torch.stack([(grasps[..., 0] - anchors[..., 0]) / s,
                        (grasps[..., 1] - anchors[..., 1]) / s,
                        torch.log(grasps[..., 2] / s), torch.log(grasps[..., 3] / s),
                        wrap_angle(grasps[..., 4] - anchors[..., 4]) / (math.pi / k)], dim=-1)


def decode(offsets: Tensor, anchors: Tensor, k: int) -> Tensor:
    """Inverse of :func:`encode`: grasps ``(…, 5)`` in pixels, θ wrapped into [−π/2, π/2);
    ``t_w``, ``t_h`` are clipped to ±log(1000/16) so that ``w``, ``h`` stay finite and positive."""
    s = anchors[..., 2]
    return torch.stack([anchors[..., 0] + offsets[..., 0] * s,
                        anchors[..., 1] + offsets[..., 1] * s,
                        s * torch.exp(offsets[..., 2].clamp(-LOG_SIZE_CLIP, LOG_SIZE_CLIP)),
                        s * torch.exp(offsets[..., 3].clamp(-LOG_SIZE_CLIP, LOG_SIZE_CLIP)),
                        wrap_angle(anchors[..., 4] + offsets[..., 4] * (math.pi / k))], dim=-1)


def match_anchors(grasps: Tensor, feature_hw: tuple[int, int], image_hw: tuple[int, int],
                  k: int) -> Tensor:
    """Angle matching (module doc): index ``(Hf, Wf, k)`` of each anchor's ground truth, −1 if
    negative. ``grasps`` ``(G, 5)`` in input pixels; the cell of a centre is
    ``⌊y / (H / Hf)⌋, ⌊x / (W / Wf)⌋`` clamped to the map."""
    (hf, wf), (h, w) = feature_hw, image_hw
    matched = torch.full((hf * wf * k,), -1, dtype=torch.long, device=grasps.device)
    if len(grasps) == 0:
        return matched.view(hf, wf, k)
    sy, sx = h / hf, w / wf
    i = torch.floor(grasps[:, 1] / sy).long().clamp(0, hf - 1)
    j = torch.floor(grasps[:, 0] / sx).long().clamp(0, wf - 1)
    diff = wrap_angle(grasps[:, 4, None] - anchor_angles(k).to(grasps.device)[None, :]).abs()
    a = diff.argmin(dim=1)
    flat = (i * wf + j) * k + a
    # One ground truth per anchor: the one whose centre is nearest the cell centre.
    dist = torch.hypot(grasps[:, 0] - (j + 0.5) * sx, grasps[:, 1] - (i + 0.5) * sy)
    order = torch.argsort(dist, stable=True)
    uniq, inv = torch.unique(flat[order], return_inverse=True)
    first = torch.full((len(uniq),), len(order), dtype=torch.long, device=grasps.device)
    first = first.scatter_reduce(0, inv, torch.arange(len(order), device=grasps.device), "amin")
    matched[uniq] = order[first]
    return matched.view(hf, wf, k)


def fcgn_loss(logits: Tensor, offsets: Tensor, anchors: Tensor, grasps: list[Tensor],
              image_hw: tuple[int, int], neg_pos_ratio: float = 3.0, min_negatives: int = 16,
              reg_weight: float = 1.0) -> dict[str, Tensor]:
    """Classification + regression loss of FCGN (module doc).

    ``logits`` ``(N, Hf, Wf, k, 2)`` (index 1 = graspable), ``offsets`` ``(N, Hf, Wf, k, 5)``,
    ``anchors`` ``(Hf, Wf, k, 5)``, ``grasps`` ``N`` tensors ``(G_i, 5)`` in input pixels.
    ``loss_cls`` is the mean cross-entropy over the positives and mined negatives of all images;
    ``loss_reg`` is ``reg_weight`` times the smooth-L1 summed over the 5 offsets, mean over
    positives (exactly 0 without any). Returns ``{"loss_cls", "loss_reg"}``, whose sum is the
    training loss (:class:`oognet.baselines.common.GraspModel`: the loop minimises the sum).
    """
    n, hf, wf, k, _ = logits.shape
    if len(grasps) != n:
        raise ValueError(f"got {len(grasps)} grasp tensors for {n} images")
    ce_sum = logits.new_zeros(())
    n_cls = 0
    reg_preds, reg_targets = [], []
    for b in range(n):
        g = grasps[b].to(logits)
        if g.ndim != 2 or g.shape[1] != 5:
            raise ValueError(f"grasps[{b}] must have shape (G, 5), got {tuple(g.shape)}")
        matched = match_anchors(g, (hf, wf), image_hw, k).flatten()
        pos = matched >= 0
        labels = pos.long()
        ce = F.cross_entropy(logits[b].reshape(-1, 2), labels, reduction="none")
        n_pos = int(pos.sum())
        n_neg = min(max(int(neg_pos_ratio * n_pos), min_negatives), int((~pos).sum()))
        hardest = ce.detach().masked_fill(pos, -math.inf).topk(n_neg).indices
        ce_sum = ce_sum + ce[pos].sum() + ce[hardest].sum()
        n_cls += n_pos + n_neg
        if n_pos:
            reg_preds.append(offsets[b].reshape(-1, 5)[pos])
            reg_targets.append(encode(g[matched[pos]], anchors.reshape(-1, 5)[pos], k))
    loss_cls = ce_sum / max(n_cls, 1)
    if reg_preds:
        pred, target = torch.cat(reg_preds), torch.cat(reg_targets)
        loss_reg = F.smooth_l1_loss(pred, target, reduction="none", beta=1.0).sum(1).mean()
    else:
        loss_reg = offsets.sum() * 0.0  # no positives: exactly zero, still in the graph
    return {"loss_cls": loss_cls, "loss_reg": reg_weight * loss_reg}


def rotated_nms(grasps: Tensor, scores: Tensor, iou_threshold: float,
                max_keep: int | None = None) -> Tensor:
    """Greedy NMS over grasp rectangles by their exact Jaccard index (eq. 4.18, the polygons of
    :func:`oognet.metrics.rectangle.grasp_polygons`).

    ``grasps`` ``(G, 5)``, ``scores`` ``(G,)``; returns up to ``max_keep`` kept indices, best score
    first. Only pairs whose circumscribed circles meet are intersected (the others have IoU 0).
    """
    order = torch.argsort(scores, descending=True).cpu()
    g = grasps[order].detach().cpu().double().numpy()
    polys = grasp_polygons(g) if len(g) else np.zeros(0, dtype=object)
    area = g[:, 2] * g[:, 3]
    reach = np.hypot(g[:, 2], g[:, 3]) / 2
    suppressed = np.zeros(len(g), dtype=bool)
    keep: list[int] = []
    for r in range(len(g)):
        if suppressed[r]:
            continue
        keep.append(r)
        if len(keep) == max_keep:
            break
        rest = np.flatnonzero(~suppressed[r + 1:]) + r + 1
        rest = rest[np.hypot(*(g[rest, :2] - g[r, :2]).T) < reach[r] + reach[rest]]
        inter = shapely.area(shapely.intersection(polys[r], polys[rest]))
        suppressed[rest[inter / (area[r] + area[rest] - inter) > iou_threshold]] = True
    return order[torch.tensor(keep, dtype=torch.long)].to(grasps.device)


class FCGN(nn.Module):
    """FCGN (Zhou et al. 2018) on 3-channel images in [0, 1]; see the module docstring.

    ``loss(images, grasps)`` trains (call ``.train()``); ``predict(images)`` decodes (call
    ``.eval()`` first, as for torchvision's detectors). ``forward`` returns the raw head outputs
    ``(logits (N, Hf, Wf, k, 2), offsets (N, Hf, Wf, k, 5))``.
    """

    def __init__(self, backbone: str = "resnet50", pretrained: bool = False,
                 weights_path: str | os.PathLike[str] | None = None, num_anchor_angles: int = 6,
                 in_channels: int = 3, anchor_size: float = PAPER_ANCHOR_SIZE_PX, *,
                 anchor_reference_px: float | None = PAPER_INPUT_PX, head_channels: int = 256,
                 neg_pos_ratio: float = 3.0, min_negatives: int = 16, reg_weight: float = 1.0,
                 score_threshold: float = 0.01, pre_nms_top_k: int = 200, nms_iou: float = 0.5,
                 detections_per_image: int = 100) -> None:
        super().__init__()
        if in_channels != 3:
            raise ValueError(f"in_channels must be 3 (FCGN takes RGB or RGD on an ImageNet "
                             f"ResNet), got {in_channels}")
        if num_anchor_angles < 1:
            raise ValueError(f"num_anchor_angles must be >= 1, got {num_anchor_angles}")
        if not anchor_size > 0:
            raise ValueError(f"anchor_size must be > 0 pixels, got {anchor_size}")
        if backbone not in EXTRACTORS:
            raise ValueError(f"backbone must be one of {tuple(EXTRACTORS)}, got {backbone!r}")
        net = load_resnet(backbone, weights_path, pretrained)
        self.features = nn.Sequential(net.conv1, net.bn1, net.relu, net.maxpool,
                                      net.layer1, net.layer2, net.layer3)
        k = num_anchor_angles
        self.head = nn.Sequential(
            nn.Conv2d(EXTRACTORS[backbone].channels, head_channels, 3, padding=1), nn.ReLU())
        self.cls = nn.Conv2d(head_channels, 2 * k, 1)
        self.reg = nn.Conv2d(head_channels, 5 * k, 1)
        for conv in (self.head[0], self.cls, self.reg):
            nn.init.normal_(conv.weight, std=0.01)
            nn.init.zeros_(conv.bias)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.backbone_name = backbone
        self.k = k
        self.anchor_size = float(anchor_size)
        self.anchor_reference_px = anchor_reference_px
        self.neg_pos_ratio = neg_pos_ratio
        self.min_negatives = min_negatives
        self.reg_weight = reg_weight
        self.score_threshold = score_threshold
        self.pre_nms_top_k = pre_nms_top_k
        self.nms_iou = nms_iou
        self.detections_per_image = detections_per_image

    def anchor_size_px(self, image_hw: tuple[int, int]) -> float:
        """Anchor side in input pixels: ``anchor_size`` scaled by the shorter side over
        ``anchor_reference_px`` (``None``: ``anchor_size`` as is)."""
        if self.anchor_reference_px is None:
            return self.anchor_size
        return self.anchor_size * min(image_hw) / self.anchor_reference_px

    def forward(self, images: Tensor) -> tuple[Tensor, Tensor]:
        if images.ndim != 4 or images.shape[1] != 3 or not images.is_floating_point():
            raise ValueError(f"expected float (N, 3, H, W) images in [0, 1], got "
                             f"{images.dtype} {tuple(images.shape)}")
        lo, hi = torch.aminmax(images.detach())
        if lo < -1e-3 or hi > 1 + 1e-3:
            raise ValueError(f"images must be in [0, 1] (the model normalises them), got values "
                             f"in [{float(lo):.3g}, {float(hi):.3g}]")
        x = self.head(self.features((images - self.mean) / self.std))
        n, _, hf, wf = x.shape
        logits = self.cls(x).permute(0, 2, 3, 1).reshape(n, hf, wf, self.k, 2)
        offsets = self.reg(x).permute(0, 2, 3, 1).reshape(n, hf, wf, self.k, 5)
        return logits, offsets

    def anchors_for(self, logits: Tensor, image_hw: tuple[int, int]) -> Tensor:
        """Anchors ``(Hf, Wf, k, 5)`` of the map of ``logits`` ``(N, Hf, Wf, k, 2)``."""
        return oriented_anchors(tuple(logits.shape[1:3]), image_hw, self.k,
                                self.anchor_size_px(image_hw), logits.device)

    def loss(self, images: Tensor, grasps: list[Tensor]) -> dict[str, Tensor]:
        """Training losses ``{"loss_cls", "loss_reg"}`` of :func:`fcgn_loss`; minimise their sum.

        ``images`` ``(N, 3, H, W)`` in [0, 1]; ``grasps`` ``N`` tensors ``(G_i, 5)`` in input
        pixels and radians (``G_i`` may be 0).
        """
        image_hw = (images.shape[-2], images.shape[-1])
        logits, offsets = self(images)
        return fcgn_loss(logits, offsets, self.anchors_for(logits, image_hw), grasps, image_hw,
                         self.neg_pos_ratio, self.min_negatives, self.reg_weight)

    @torch.no_grad()
    def predict(self, images: Tensor) -> list[tuple[Tensor, Tensor]]:
        """Per image: grasps ``(G, 5)`` in input pixels and radians and graspable probabilities
        ``(G,)`` in [0, 1], sorted descending, after top-k and rotated NMS (module doc)."""
        image_hw = (images.shape[-2], images.shape[-1])
        logits, offsets = self(images)
        anchors = self.anchors_for(logits, image_hw).reshape(-1, 5)
        scores = logits.softmax(-1)[..., 1].reshape(len(images), -1)
        out = []
        for b in range(len(images)):
            s = scores[b]
            top = s.topk(min(self.pre_nms_top_k, len(s))).indices
            top = top[s[top] > self.score_threshold]
            g = decode(offsets[b].reshape(-1, 5)[top], anchors[top], self.k)
            keep = rotated_nms(g, s[top], self.nms_iou, self.detections_per_image)
            out.append((g[keep], s[top][keep]))
        return out
