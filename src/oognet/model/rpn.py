"""OOGNet's region proposal network (thesis 4.4.1): torchvision's Faster R-CNN RPN on the
merged RGB-D feature map, with 9 anchors per location (3 scales × 3 aspect ratios).

Shapes: ``N`` images, ``A`` = 9 anchors per location, ``P`` proposals per image.

Trained with the Faster R-CNN loss as torchvision computes it (binary cross-entropy on
objectness and smooth L1 on the anchor box codes, over 256 sampled anchors per image).

4.4.1 fixes the number of scales (3), not their sizes. The profiles scale Faster R-CNN's
128-256-512 px (PASCAL objects in ~600 px images) to their input; tabletop objects seen from
the thesis' camera can be far smaller (the rendered set's median object is ~21 px in a 224 px
input, ~12 px at the CPU profile's 128 px). :func:`fit_anchor_sizes` offers the data-driven
alternative (``model.anchor_sizes=fit``): the 3 scales at quantiles of the square root of box
area of the training set in network-input pixels (``ANCHOR_QUANTILES``), in the spirit of
YOLOv2's k-means anchors.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.rpn import RegionProposalNetwork, RPNHead

ASPECT_RATIOS = (0.5, 1.0, 2.0)  # height / width, 4.4.1
ANCHOR_QUANTILES = (0.1, 0.5, 0.9)  # of sqrt(box area): the 3 scales (ours, see module)


def input_scale(height: int, width: int, min_size: int, max_size: int) -> float:
    """The factor by which torchvision's ``GeneralizedRCNNTransform`` resizes an image of
    ``height`` × ``width`` px: its shorter side to ``min_size`` unless the longer side would
    then exceed ``max_size``."""
    return min(min_size / min(height, width), max_size / max(height, width))


def fit_anchor_sizes(boxes: Sequence[Tensor], image_sizes: Sequence[tuple[int, int]],
                     min_size: int, max_size: int,
                     quantiles: tuple[float, float, float] = ANCHOR_QUANTILES,
                     ) -> tuple[float, float, float]:
    """The 3 anchor scales (px of the network input, rounded to 0.5 px) at ``quantiles`` of
    ``sqrt(w·h)`` of the training boxes: ``boxes[i]`` ``(R_i, 4)`` x1y1x2y2 in the pixels of
    an image of ``image_sizes[i] = (height, width)``, resized as the model's transform does
    (:func:`input_scale`)."""
    if len(boxes) != len(image_sizes):
        raise ValueError(f"{len(boxes)} box sets for {len(image_sizes)} image sizes")
    if len(quantiles) != 3 or not all(0 <= q <= 1 for q in quantiles):
        raise ValueError(f"need 3 quantiles in [0, 1], got {quantiles}")
    sizes = [torch.sqrt((b[:, 2] - b[:, 0]).clamp(min=0) * (b[:, 3] - b[:, 1]).clamp(min=0))
             * input_scale(h, w, min_size, max_size)
             for b, (h, w) in zip(boxes, image_sizes, strict=True)]
    flat = torch.cat([s.double() for s in sizes]) if sizes else torch.zeros(0)
    flat = flat[flat > 0]
    if not flat.numel():
        raise ValueError("no training box with a positive area to fit anchor sizes to")
    q = torch.quantile(flat, torch.tensor(quantiles, dtype=torch.float64))
    fitted = [max(0.5, round(2 * float(v)) / 2) for v in q]
    return fitted[0], fitted[1], fitted[2]


def oognet_rpn(in_channels: int, anchor_sizes: tuple[float, float, float] = (32.0, 64.0, 128.0),
               aspect_ratios: tuple[float, float, float] = ASPECT_RATIOS,
               head: RPNHead | None = None,
               pre_nms_top_n: dict[str, int] | None = None,
               post_nms_top_n: dict[str, int] | None = None,
               fg_iou_thresh: float = 0.7, bg_iou_thresh: float = 0.3,
               batch_size_per_image: int = 256, positive_fraction: float = 0.5,
               nms_thresh: float = 0.7) -> RegionProposalNetwork:
    """The RPN on one feature map of ``in_channels``. ``anchor_sizes`` are the 3 scales in
    input pixels (Faster R-CNN's 128-512 for ~600 px images, scaled to OOGNet's 224 px input);
    IoU thresholds and sampling are Faster R-CNN's. ``head`` defaults to torchvision's
    ``RPNHead`` (3×3 conv at ``in_channels``, then objectness and box codes for each anchor).
    """
    if len(anchor_sizes) != 3 or len(aspect_ratios) != 3:
        raise ValueError(f"4.4.1 uses 3 scales and 3 aspect ratios, got {anchor_sizes} and "
                         f"{aspect_ratios}")
    if not isinstance(in_channels, int) or in_channels <= 0:
        raise ValueError(f"in_channels must be a positive int, got {in_channels!r}")
    anchors = AnchorGenerator(sizes=(tuple(anchor_sizes),), aspect_ratios=(tuple(aspect_ratios),))
    head = head or RPNHead(in_channels, anchors.num_anchors_per_location()[0])
    return RegionProposalNetwork(
        anchors, head, fg_iou_thresh, bg_iou_thresh, batch_size_per_image, positive_fraction,
        pre_nms_top_n or {"training": 2000, "testing": 1000},
        post_nms_top_n or {"training": 2000, "testing": 300}, nms_thresh)
