"""mAPg (thesis 4.7.3): object-detection AP where a detection also needs a correct grasp.

Matching, stated exactly because published multi-object evaluators differ here:

1. Per class, all detections of that class over all images are sorted by score, highest first
   (ties keep input order: image order, then detection order).
2. Each detection is matched to at most one ground-truth object, and each ground-truth object to
   at most one detection. The candidates are the not yet matched ground-truth objects of the same
   image and class whose box IoU with the detection is > 0.5 (condition 1 of 4.7.3) *and* for
   which the detection's grasp passes the rectangle metric against one of that object's grasp
   rectangles (condition 2, eq. 4.18). Among the candidates the one with the highest box IoU is
   taken; the detection is a true positive. With no candidate it is a false positive.
3. AP per class uses all-point interpolation (area under the monotone precision envelope,
   PASCAL VOC 2010+), recall relative to the number of ground-truth objects of the class.
   mAPg is the mean over the classes that have ground truth; a class with ground truth but no
   detections scores 0. Classes with no ground truth are left out of the mean.

Plain detection mAP (pycocotools) and the top-1 grasp success per ground-truth object are
reported beside it, so that detection errors and grasp errors can be told apart.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
from torchvision.ops import box_iou

from oognet.metrics.rectangle import (
    GRASP_OUTCOMES,
    correct_matrix,
    grasp_outcome_and_angle_error,
)

BOX_IOU_THRESHOLD = 0.5  # 4.7.3, condition 1


@dataclass(frozen=True)
class GroundTruth:
    """One image's objects: boxes (K, 4) x1y1x2y2 px, labels (K,), grasps K arrays (Gk, 5)."""

    boxes: np.ndarray
    labels: np.ndarray
    grasps: Sequence[np.ndarray]
    image_size: tuple[int, int] = (480, 640)  # (height, width), for pycocotools


@dataclass(frozen=True)
class Predictions:
    """One image's detections: boxes (N, 4) x1y1x2y2, labels (N,), scores (N,), one grasp (N, 5)."""

    boxes: np.ndarray
    labels: np.ndarray
    scores: np.ndarray
    grasps: np.ndarray


@dataclass
class GraspEvaluation:
    """Everything the evaluator prints; AP values in [0, 1]."""

    mapg: float
    ap_per_class: dict[int, float]
    detection_map: float  # pycocotools AP@[.5:.95]
    detection_ap50: float  # pycocotools AP@.5
    top1_grasp_success: float  # fraction of ground-truth objects whose best detection grasps
    n_ground_truth: dict[int, int] = field(default_factory=dict)
    top1_outcomes: dict[str, int] = field(default_factory=dict)  # see top1_grasp_outcomes
    # see top1_angle_errors_deg: one value per detected object whose top-1 grasp overlaps
    top1_angle_errors_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Box IoU ``(N, M)`` via torchvision."""
    ta = torch.as_tensor(np.asarray(a, dtype=np.float64).reshape(-1, 4))
    tb = torch.as_tensor(np.asarray(b, dtype=np.float64).reshape(-1, 4))
    return box_iou(ta, tb).numpy()


def _grasp_ok(pred_grasps: np.ndarray, gt_grasps: Sequence[np.ndarray]) -> np.ndarray:
    """Boolean ``(N, K)``: detection i's grasp is correct for ground-truth object k."""
    out = np.zeros((len(pred_grasps), len(gt_grasps)), dtype=bool)
    if len(pred_grasps) == 0:
        return out
    for k, g in enumerate(gt_grasps):
        if len(g):
            out[:, k] = correct_matrix(pred_grasps, g).any(axis=1)
    return out


def average_precision(tp_sorted: np.ndarray, n_ground_truth: int) -> float:
    """All-point interpolated AP from true-positive flags sorted by descending score."""
    if n_ground_truth == 0:
        raise ValueError("AP is undefined without ground truth")
    tp = np.asarray(tp_sorted, dtype=np.float64)
    if tp.size == 0:
        return 0.0
    ctp = np.cumsum(tp)
    recall = ctp / n_ground_truth
    precision = ctp / np.arange(1, tp.size + 1)
    r = np.concatenate([[0.0], recall, [1.0]])
    p = np.concatenate([[0.0], precision, [0.0]])
    p = np.maximum.accumulate(p[::-1])[::-1]  # monotone envelope
    step = np.flatnonzero(r[1:] != r[:-1])
    return float(np.sum((r[step + 1] - r[step]) * p[step + 1]))


def mapg(gts: Sequence[GroundTruth],
         preds: Sequence[Predictions]) -> tuple[float, dict[int, float]]:
    """mAPg and AP per class, with the matching rule of the module docstring."""
    if len(gts) != len(preds):
        raise ValueError(f"{len(gts)} ground-truth images but {len(preds)} prediction images")
    ious = [_iou(p.boxes, g.boxes) for g, p in zip(gts, preds, strict=True)]
    oks = [_grasp_ok(p.grasps, g.grasps) for g, p in zip(gts, preds, strict=True)]
    classes = sorted({int(c) for g in gts for c in g.labels})
    ap: dict[int, float] = {}
    for c in classes:
        dets = [(-float(p.scores[i]), n, i) for n, p in enumerate(preds)
                for i in np.flatnonzero(np.asarray(p.labels) == c)]
        dets.sort(key=lambda d: d[0])  # stable: ties keep image then detection order
        matched = [np.zeros(len(g.labels), dtype=bool) for g in gts]
        tp = np.zeros(len(dets), dtype=bool)
        for k, (_, n, i) in enumerate(dets):
            cand = ((np.asarray(gts[n].labels) == c) & ~matched[n]
                    & (ious[n][i] > BOX_IOU_THRESHOLD) & oks[n][i])
            if cand.any():
                j = int(np.argmax(np.where(cand, ious[n][i], -1.0)))
                matched[n][j] = True
                tp[k] = True
        n_gt = sum(int(np.sum(np.asarray(g.labels) == c)) for g in gts)
        ap[c] = average_precision(tp, n_gt)
    return (float(np.mean(list(ap.values()))) if ap else float("nan")), ap


def _top1_grasps(gts: Sequence[GroundTruth], preds: Sequence[Predictions],
                 ) -> Iterator[tuple[np.ndarray | None, np.ndarray]]:
    """Per ground-truth object, the grasp ``(5,)`` of its top-1 detection (the highest-scoring
    one of its class with box IoU > 0.5; None when there is none) and the object's grasp
    rectangles ``(M, 5)``."""
    for g, p in zip(gts, preds, strict=True):
        iou = _iou(p.boxes, g.boxes)
        for j, c in enumerate(np.asarray(g.labels)):
            hit = (np.asarray(p.labels) == c) & (iou[:, j] > BOX_IOU_THRESHOLD)
            best = int(np.argmax(np.where(hit, p.scores, -np.inf))) if hit.any() else None
            yield (None if best is None else np.asarray(p.grasps)[best],
                   np.asarray(g.grasps[j]))


def top1_report(gts: Sequence[GroundTruth], preds: Sequence[Predictions],
                ) -> tuple[dict[str, int], np.ndarray]:
    """:func:`top1_grasp_outcomes` and :func:`top1_angle_errors_deg` in one pass."""
    counts = dict.fromkeys(("undetected", *GRASP_OUTCOMES), 0)
    errors = []
    for grasp, rects in _top1_grasps(gts, preds):
        if grasp is None:
            counts["undetected"] += 1
            continue
        outcome, error = grasp_outcome_and_angle_error(grasp, rects)
        counts[outcome] += 1
        if not math.isnan(error):
            errors.append(error)
    return counts, np.degrees(np.array(errors, dtype=float))


def top1_grasp_outcomes(gts: Sequence[GroundTruth], preds: Sequence[Predictions],
                        ) -> dict[str, int]:
    """Per ground-truth object, its top-1 detection (the highest-scoring one of its class with
    box IoU > 0.5) and how that detection's grasp fares under the rectangle metric
    (:func:`oognet.metrics.rectangle.grasp_outcome`): counts of ``"undetected"`` (no such
    detection) and of each of :data:`~oognet.metrics.rectangle.GRASP_OUTCOMES`. They tell a
    grasp that is misplaced or missized from one that is turned wrong."""
    return top1_report(gts, preds)[0]


def top1_angle_errors_deg(gts: Sequence[GroundTruth], preds: Sequence[Predictions],
                          ) -> np.ndarray:
    """Orientation errors (degrees, in [0, 90]) of the top-1 grasps that overlap one of
    their object's rectangles (:func:`oognet.metrics.rectangle.overlap_angle_error_rad`),
    one per such object. Under 30° they are the ``"correct"`` outcomes of
    :func:`top1_grasp_outcomes`, from 30° the ``"angle"`` ones; their spread tells a grasp
    turned a little too far from one turned across the object."""
    return top1_report(gts, preds)[1]


def top1_grasp_success(gts: Sequence[GroundTruth], preds: Sequence[Predictions]) -> float:
    """Fraction of ground-truth objects whose highest-scoring same-class detection with box
    IoU > 0.5 has a correct grasp; an object without such a detection counts as a failure."""
    return _success_rate(top1_grasp_outcomes(gts, preds))


def _success_rate(outcomes: dict[str, int]) -> float:
    """Fraction ``"correct"`` of the objects counted by :func:`top1_grasp_outcomes`."""
    total = sum(outcomes.values())
    return outcomes["correct"] / total if total else float("nan")


def coco_detection_map(gts: Sequence[GroundTruth],
                       preds: Sequence[Predictions]) -> tuple[float, float]:
    """Plain box detection (AP@[.5:.95], AP@.5) with pycocotools, ignoring grasps."""
    images, anns, results = [], [], []
    cats = sorted({int(c) for g in gts for c in g.labels})
    for n, (g, p) in enumerate(zip(gts, preds, strict=True)):
        images.append({"id": n, "height": g.image_size[0], "width": g.image_size[1]})
        for b, c in zip(np.asarray(g.boxes, dtype=float), g.labels, strict=True):
            w, h = b[2] - b[0], b[3] - b[1]
            anns.append({"id": len(anns) + 1, "image_id": n, "category_id": int(c),
                         "bbox": [b[0], b[1], w, h], "area": w * h, "iscrowd": 0})
        for b, c, s in zip(np.asarray(p.boxes, dtype=float), p.labels, p.scores, strict=True):
            results.append({"image_id": n, "category_id": int(c), "score": float(s),
                            "bbox": [b[0], b[1], b[2] - b[0], b[3] - b[1]]})
    if not anns or not results:
        return 0.0, 0.0
    with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
        coco = COCO()
        coco.dataset = {"images": images, "annotations": anns,
                        "categories": [{"id": c} for c in cats]}
        coco.createIndex()
        ev = COCOeval(coco, coco.loadRes(results), iouType="bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    return float(ev.stats[0]), float(ev.stats[1])


def evaluate(gts: Sequence[GroundTruth], preds: Sequence[Predictions]) -> GraspEvaluation:
    """mAPg, detection mAP and top-1 grasp success in one report."""
    m, ap = mapg(gts, preds)
    det, det50 = coco_detection_map(gts, preds)
    counts: dict[int, int] = {}
    for g in gts:
        for c in np.asarray(g.labels):
            counts[int(c)] = counts.get(int(c), 0) + 1
    outcomes, angle_errors = top1_report(gts, preds)
    return GraspEvaluation(mapg=m, ap_per_class=ap, detection_map=det, detection_ap50=det50,
                           top1_grasp_success=_success_rate(outcomes), n_ground_truth=counts,
                           top1_outcomes=outcomes, top1_angle_errors_deg=angle_errors)
