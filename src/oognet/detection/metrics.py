"""Scores of Mask R-CNN's detections (thesis 4.3.2): box and mask AP by pycocotools, and the
error of the centroids the online system flashes (eq. 4.3)."""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
from torchvision.ops import box_iou

from oognet.data.format import encode_mask
from oognet.detection.instances import Instances, object_centroids


def _xywh(box: np.ndarray) -> list[float]:
    return [float(box[0]), float(box[1]), float(box[2] - box[0]), float(box[3] - box[1])]


def coco_instance_map(gts: Sequence[Instances], preds: Sequence[Instances]) -> dict[str, float]:
    """Box and mask AP@[.5:.95] and AP@.5 by pycocotools, in [0, 1]: ``box_map``,
    ``box_ap50``, ``mask_map``, ``mask_ap50`` (0 without ground truth or detections)."""
    images, anns = [], []
    results: dict[str, list[dict[str, Any]]] = {"bbox": [], "segm": []}
    for n, (g, p) in enumerate(zip(gts, preds, strict=True)):
        images.append({"id": n, "height": g.masks.shape[1], "width": g.masks.shape[2]})
        for box, label, mask in zip(g.boxes, g.labels, g.masks, strict=True):
            anns.append({"id": len(anns) + 1, "image_id": n, "category_id": int(label),
                         "bbox": _xywh(box), "area": float(mask.sum()), "iscrowd": 0,
                         "segmentation": encode_mask(mask)})
        assert p.scores is not None, "predictions need scores"
        for box, label, score, mask in zip(p.boxes, p.labels, p.scores, p.masks, strict=True):
            base = {"image_id": n, "category_id": int(label), "score": float(score)}
            results["bbox"].append({**base, "bbox": _xywh(box)})
            results["segm"].append({**base, "segmentation": encode_mask(mask)})
    out = {"box_map": 0.0, "box_ap50": 0.0, "mask_map": 0.0, "mask_ap50": 0.0}
    if not anns or not results["bbox"]:
        return out
    cats = sorted({a["category_id"] for a in anns})
    with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
        coco = COCO()
        coco.dataset = {"images": images, "annotations": anns,
                        "categories": [{"id": c} for c in cats]}
        coco.createIndex()
        for iou_type, key in (("bbox", "box"), ("segm", "mask")):
            ev = COCOeval(coco, coco.loadRes(results[iou_type]), iouType=iou_type)
            ev.evaluate()
            ev.accumulate()
            ev.summarize()
            out[f"{key}_map"], out[f"{key}_ap50"] = float(ev.stats[0]), float(ev.stats[1])
    return out


def centroid_error(gts: Sequence[Instances], preds: Sequence[Instances], min_score: float = 0.5,
                   min_iou: float = 0.5) -> tuple[float, float]:
    """How well the centroids the online system would flash (4.3.2) match the objects.

    Per ground-truth object, the highest-scoring detection of its class with score >=
    ``min_score`` and box IoU > ``min_iou`` (and a non-empty mask); returns the median
    distance (px, in the pixels of the masks given) between its mask centroid and the true
    one (eq. 4.3), and the fraction of objects that have such a detection. NaN error when
    none has. The median, as the online system needs most centroids on their object, not a
    mean that a few bad masks dominate.
    """
    errors, total = [], 0
    for g, p in zip(gts, preds, strict=True):
        total += len(g.labels)
        assert p.scores is not None, "predictions need scores"
        keep = p.scores >= min_score
        if not len(g.labels) or not keep.any():
            continue
        iou = box_iou(torch.as_tensor(g.boxes, dtype=torch.float32),
                      torch.as_tensor(p.boxes[keep], dtype=torch.float32)).numpy()
        ok = (iou > min_iou) & (g.labels[:, None] == p.labels[keep][None, :])
        true_c, pred_c = object_centroids(g.masks), object_centroids(p.masks[keep])
        scores = p.scores[keep]
        for k in np.flatnonzero(ok.any(axis=1)):
            best = np.flatnonzero(ok[k])[np.argmax(scores[ok[k]])]
            errors.append(float(np.linalg.norm(true_c[k] - pred_c[best])))
    found = [e for e in errors if math.isfinite(e)]  # NaN: the detection's mask is empty
    return (float(np.median(found)) if found else float("nan"),
            len(found) / total if total else float("nan"))
