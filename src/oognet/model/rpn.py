"""OOGNet's region proposal network (thesis 4.4.1): torchvision's Faster R-CNN RPN on the
merged RGB-D feature map, with 9 anchors per location (3 scales × 3 aspect ratios).

Shapes: ``N`` images, ``A`` = 9 anchors per location, ``P`` proposals per image.

Trained with the Faster R-CNN loss as torchvision computes it (binary cross-entropy on
objectness and smooth L1 on the anchor box codes, over 256 sampled anchors per image).
"""

from __future__ import annotations

from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.rpn import RegionProposalNetwork, RPNHead

ASPECT_RATIOS = (0.5, 1.0, 2.0)  # height / width, 4.4.1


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
