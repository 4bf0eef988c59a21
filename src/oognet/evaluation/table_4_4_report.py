"""Table 4.4's result columns, its Markdown (ours beside the thesis') and its figures: a few
held-out scenes per model and the orientation errors of the top-1 grasps."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from bcirun.tables import markdown_table
from oognet.baselines.association import GRASP_SCORE_THRESHOLD
from oognet.data.dataset import Sample
from oognet.evaluation.rate_selection import pct
from oognet.metrics.mapg import GraspEvaluation, Predictions
from oognet.metrics.rectangle import ANGLE_TOLERANCE_RAD, GRASP_OUTCOMES

FIGURE_SCORE = 0.5  # detections drawn in predictions.png
FIGURE_FALLBACK = 3  # drawn instead when none reaches FIGURE_SCORE
OUTCOMES = (*GRASP_OUTCOMES, "undetected")  # columns top1_<outcome> (oognet.metrics.mapg)


def top1_outcome_shares(ev: GraspEvaluation) -> dict[str, float]:
    """``top1_<outcome>``: % of the test objects per top-1 grasp outcome (they sum to 100)."""
    total = sum(ev.top1_outcomes.values())
    return {f"top1_{o}": pct(ev.top1_outcomes[o] / total if total else float("nan"))
            for o in OUTCOMES}


def detections_per_image(preds: Sequence[Predictions]) -> float:
    """Mean number of detections per test image: OOGNet runs its grasp branch once per
    detection left after NMS (4.4), so its time per frame grows with this count."""
    return round(float(np.mean([len(p.boxes) for p in preds])), 2) if preds else float("nan")


def median_angle_error(ev: GraspEvaluation) -> float:
    """Median orientation error (degrees) of the top-1 grasps that overlap a rectangle of
    their object (:func:`oognet.metrics.mapg.top1_angle_errors_deg`); NaN when none does."""
    errors = ev.top1_angle_errors_deg
    return round(float(np.median(errors)), 1) if errors.size else float("nan")


def markdown(rows: list[dict[str, Any]], budget: str) -> str:
    """Table 4.4 as Markdown, ours beside the thesis', then the top-1 outcomes per row and
    the footnote (``budget`` first)."""
    scores = markdown_table(
        ["Algorithm", "mAPg (%)", "thesis mAPg (%)", "fps", "thesis fps", "detections / image",
         "box AP50 (%)", "top-1 grasp (%)", "networks run", "train (s)"],
        [[r["algorithm"], f"{r['mapg']:.1f}", f"{r['thesis_mapg']:.1f}", f"{r['fps']:.1f}",
          f"{r['thesis_fps']:.1f}", f"{r['detections_per_image']:.1f}", f"{r['box_ap50']:.1f}",
          f"{r['top1_grasp']:.1f}", r["networks"], f"{r['train_s']:.0f}"] for r in rows])
    outcomes = markdown_table(
        ["Algorithm", "correct", "angle off (overlap ok)", "overlap too small (angle ok)",
         "both fail", "no detection", "median angle error (°)"],
        [[r["algorithm"], *(f"{r[f'top1_{o}']:.1f}" for o in OUTCOMES),
          f"{r['top1_angle_error_median']:.1f}"] for r in rows])
    return (f"{scores}\n\nTop-1 grasp of each test object (% of objects; its highest-scoring "
            f"detection of its class with box IoU > 0.5, under the rectangle metric of "
            f"4.7.3):\n\n{outcomes}\n\n{budget} fps: single images incl. pre- and "
            f"post-processing; detections / image: mean over the test images, after NMS "
            f"(OOGNet runs its grasp branch once per detection); train (s): wall time, the "
            f"detector's included in the combined rows; median angle error: over the top-1 "
            f"grasps that overlap one of their object's rectangles (Jaccard > 0.25), the "
            f"orientation difference to the nearest of those in angle (under 30° = correct).\n")


def figure_panels(samples: Sequence[Sample], names: dict[int, str],
                  preds: dict[str, list[Predictions]], titles: dict[str, str]) -> list[dict]:
    """Panels for :func:`oognet.data.visualize.save_figure`: per scene the ground truth, then
    each model's detections of score >= FIGURE_SCORE (or its best FIGURE_FALLBACK) with
    their grasps."""
    panels = []
    for k, s in enumerate(samples):
        rgb = s["rgb"].permute(1, 2, 0).numpy()
        t = s["target"]
        panels.append({"rgb": rgb, "boxes": t["boxes"].numpy(),
                       "labels": [names[int(c)] for c in t["labels"]],
                       "grasps": t["grasps"].numpy(), "grasp_object": t["grasp_object"].numpy(),
                       "view_boxes": t["boxes"].numpy(),
                       "title": f"image {s['image_id']}: ground truth"})
        for key, p in preds.items():
            keep = np.flatnonzero(p[k].scores >= FIGURE_SCORE)
            shown = f"score >= {FIGURE_SCORE}"
            if len(p[k].scores) == 0:
                shown = f"no object has a grasp of score > {GRASP_SCORE_THRESHOLD}"
            elif keep.size == 0:  # an untrained model: its best few, so that one sees them
                keep = np.argsort(-p[k].scores, kind="stable")[:FIGURE_FALLBACK]
                shown = f"best {keep.size}, all scores < {FIGURE_SCORE}"
            panels.append({"rgb": rgb, "boxes": p[k].boxes[keep],
                           "labels": [names.get(int(c), str(c)) for c in p[k].labels[keep]],
                           "grasps": p[k].grasps[keep], "grasp_object": np.arange(keep.size),
                           "view_boxes": t["boxes"].numpy(),  # the same view in every column
                           "title": f"{titles[key]} ({shown})"})
    return panels


def angle_error_figure(errors: dict[str, np.ndarray]) -> Figure:
    """One histogram per model of its top-1 orientation errors (degrees, 5° bins over
    [0, 90]) as % of that model's overlapping top-1 grasps, the 30° tolerance of 4.7.3 marked."""
    fig = Figure(figsize=(3.2 * len(errors), 2.8), layout="constrained")
    axes = fig.subplots(1, len(errors), sharey=True, squeeze=False)[0]
    tolerance = math.degrees(ANGLE_TOLERANCE_RAD)
    for ax, (title, e) in zip(axes, errors.items(), strict=True):
        weights = np.full(e.shape, 100.0 / e.size) if e.size else None
        ax.hist(e, bins=np.arange(0.0, 91.0, 5.0), weights=weights, color="tab:blue")
        ax.axvline(tolerance, color="tab:red", linestyle="--", linewidth=1)
        median = f"median {np.median(e):.1f}°" if e.size else "none overlaps"
        ax.set_title(f"{textwrap.fill(title, 36)}\nn = {e.size}, {median}", fontsize=8)
        ax.set_xlabel("orientation error (°)")
        ax.set_xlim(0, 90)
    axes[0].set_ylabel("% of top-1 grasps that overlap")
    return fig
