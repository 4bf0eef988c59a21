"""The object detector the online system loads (thesis 4.3.2, Algorithm 3 line 28): Mask
R-CNN behind one call that returns each object's class, box, mask and centroid (eq. 4.3)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
from torchvision.models.detection import MaskRCNN

from oognet.detection.checkpoint import load_maskrcnn
from oognet.detection.instances import (
    MASK_THRESHOLD,
    image_tensor,
    object_centroids,
    predicted_instances,
)


@dataclass(frozen=True)
class DetectedObject:
    """One object as 4.3.2 needs it, in the pixels of the input image: ``box`` x1, y1, x2, y2;
    ``mask`` ``(H, W)`` bool; ``centroid`` (x, y) of the mask (eq. 4.3, NaN if empty)."""

    class_name: str
    label: int
    score: float
    box: tuple[float, float, float, float]
    mask: np.ndarray
    centroid: tuple[float, float]


class ObjectDetector:
    """Mask R-CNN behind one call: ``detector(rgb) -> list[DetectedObject]``, best first;
    ``rgb`` ``(H, W, 3)`` uint8. Detections scoring below ``min_score`` are dropped."""

    def __init__(self, model: MaskRCNN, device: str | torch.device = "cpu",
                 min_score: float = 0.0, mask_threshold: float = MASK_THRESHOLD) -> None:
        names = model.config.get("class_names")
        if not names:
            raise ValueError("the model has no class names; build it with class_names=[...]")
        self.class_names: list[str] = list(names)
        self.device = torch.device(device)
        self.model = model.eval().to(self.device)
        self.min_score, self.mask_threshold = min_score, mask_threshold

    def __call__(self, rgb: np.ndarray) -> list[DetectedObject]:
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
                or rgb.shape[2] != 3:
            raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got "
                             f"{getattr(rgb, 'shape', None)} {getattr(rgb, 'dtype', type(rgb))}")
        image = image_tensor(torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))))
        with torch.no_grad():
            out = self.model([image.to(self.device)])[0]
        found = predicted_instances(out, self.mask_threshold)
        assert found.scores is not None
        centroids = object_centroids(found.masks)
        return [DetectedObject(class_name=self.class_names[int(lab) - 1], label=int(lab),
                               score=float(s), box=tuple(float(v) for v in b), mask=m,
                               centroid=(float(c[0]), float(c[1])))
                for b, lab, s, m, c in zip(found.boxes, found.labels, found.scores, found.masks,
                                           centroids, strict=True)
                if s >= self.min_score]


def load_object_detector(path: str | os.PathLike[str], device: str | torch.device = "cpu",
                         min_score: float = 0.0) -> ObjectDetector:
    """An :class:`ObjectDetector` from a file written by
    :func:`~oognet.detection.checkpoint.save_maskrcnn`.

    Parameters
    ----------
    path : str or PathLike
        The Mask R-CNN file (a run's ``maskrcnn.pt``).
    device : str or torch.device
        Where the model runs.
    min_score : float
        Detections scoring below it are dropped.

    Returns
    -------
    ObjectDetector
        ``detector(rgb)`` -> :class:`DetectedObject` list, best first.
    """
    return ObjectDetector(load_maskrcnn(path), device, min_score)
