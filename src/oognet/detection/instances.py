"""One image's objects as Mask R-CNN sees them (thesis 4.3.2): boxes, labels, masks and scores
of the ground truth and of the predictions, and the mask centroids of eq. 4.3.

Shapes: ``R`` objects, ``H`` x ``W`` the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from torch import Tensor

from oognet.data.dataset import Sample

MASK_THRESHOLD = 0.5  # mask probability -> pixel of the object (torchvision's convention)


def object_centroids(masks: np.ndarray) -> np.ndarray:
    """eq. 4.3: the centroid ``(X_c, Y_c)`` of each mask, the mean column and row of its pixels.

    ``masks`` ``(R, H, W)`` bool -> ``(R, 2)`` float ``(x, y)`` in pixel indices (the centre of
    pixel (0, 0) is (0, 0), as the camera model's principal point); NaN for an empty mask.
    """
    masks = np.asarray(masks)
    if masks.dtype != bool or masks.ndim != 3:
        raise ValueError(f"masks must be (R, H, W) bool (threshold probabilities first), got "
                         f"{masks.shape} {masks.dtype}")
    n = masks.sum(axis=(1, 2)).astype(float)
    x = masks.sum(axis=1) @ np.arange(masks.shape[2], dtype=float)  # column counts . x
    y = masks.sum(axis=2) @ np.arange(masks.shape[1], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n[:, None] > 0, np.stack([x, y], axis=1) / n[:, None], np.nan)


def image_tensor(rgb: Tensor) -> Tensor:
    """uint8 ``(3, H, W)`` RGB -> Mask R-CNN's float input in 0-1 (it normalises itself)."""
    return rgb.float() / 255


@dataclass(frozen=True)
class Instances:
    """One image's objects: boxes ``(R, 4)`` x1y1x2y2 px, labels ``(R,)``, masks ``(R, H, W)``
    bool and, for predictions, scores ``(R,)``."""

    boxes: np.ndarray
    labels: np.ndarray
    masks: np.ndarray
    scores: np.ndarray | None = None


def ground_truth_instances(sample: Sample) -> Instances:
    """The objects of a :class:`~oognet.data.dataset.GraspDataset` sample."""
    t = sample["target"]
    return Instances(boxes=t["boxes"].cpu().numpy(), labels=t["labels"].cpu().numpy(),
                     masks=t["masks"].cpu().numpy().astype(bool))


def predicted_instances(output: dict[str, Tensor],
                        mask_threshold: float = MASK_THRESHOLD) -> Instances:
    """Mask R-CNN's output for one image, masks ``(R, 1, H, W)`` thresholded to bool."""
    return Instances(boxes=output["boxes"].detach().cpu().numpy(),
                     labels=output["labels"].cpu().numpy(),
                     masks=(output["masks"][:, 0] > mask_threshold).cpu().numpy(),
                     scores=output["scores"].detach().cpu().numpy())
