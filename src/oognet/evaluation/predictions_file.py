"""A predictions file (:mod:`oognet.metrics.results_file`) scored on a grasp dataset: mAPg
(4.7.3), detection mAP and top-1 grasp success, as printed lines, per-class rows and scene
panels (Figs. 4.19-4.28)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from bcirun.tables import markdown_table
from oognet.data.datamodule import split_image_ids
from oognet.data.dataset import GraspDataset
from oognet.metrics.mapg import GraspEvaluation, Predictions, evaluate
from oognet.metrics.results_file import ground_truth, load_predictions


@dataclass
class FileEvaluation:
    """The images scored, their predictions, the evaluation, the detections on images
    outside the split (left out) and the seconds that reading and scoring took."""

    image_ids: list[int]
    predictions: list[Predictions]
    evaluation: GraspEvaluation
    n_other: int
    seconds: float


def evaluate_file(dataset: GraspDataset, predictions: str | os.PathLike[str], split: str = "test",
                  seed: int = 0) -> FileEvaluation:
    """Score ``predictions`` on ``dataset``'s ``split``: ``"test"`` is the test part of the
    datamodule's 4:1 split for ``seed``, ``"all"`` every image."""
    all_ids = [im["id"] for im in dataset.coco["images"]]
    ids = split_image_ids(all_ids, seed)[1] if split == "test" else all_ids
    start = time.perf_counter()
    gts = ground_truth(dataset.coco, ids)
    preds, n_other = load_predictions(predictions, ids, set(all_ids))
    ev = evaluate(gts, preds)
    return FileEvaluation(ids, preds, ev, n_other, time.perf_counter() - start)


def report_lines(result: FileEvaluation, categories: dict[int, str]) -> list[str]:
    """The evaluation as the lines ``scripts/eval_grasps.py`` prints (values in %)."""
    ev = result.evaluation
    lines = [f"{len(result.image_ids)} images, {sum(ev.n_ground_truth.values())} objects, "
             f"{sum(len(p.labels) for p in result.predictions)} detections "
             f"({result.seconds:.2f} s); {result.n_other} detections on images outside the "
             f"split left out", f"{'class':<16}{'n_gt':>6}{'APg':>8}"]
    lines += [f"{categories[c]:<16}{ev.n_ground_truth[c]:>6}{100 * ap_c:>8.1f}"
              for c, ap_c in ev.ap_per_class.items()]
    lines += [f"{'mAPg':<22}{100 * ev.mapg:>8.1f}",
              f"{'detection mAP':<22}{100 * ev.detection_map:>8.1f}   (COCO AP@[.5:.95])",
              f"{'detection AP50':<22}{100 * ev.detection_ap50:>8.1f}",
              f"{'top-1 grasp success':<22}{100 * ev.top1_grasp_success:>8.1f}   (% of objects)",
              "top-1 outcomes (objects): "
              + ", ".join(f"{name} {n}" for name, n in ev.top1_outcomes.items())]
    errors = ev.top1_angle_errors_deg
    if errors.size:
        lines.append(f"orientation error of the {errors.size} top-1 grasps that overlap a "
                     f"rectangle: median {np.median(errors):.1f}°, 90th percentile "
                     f"{np.percentile(errors, 90):.1f}°")
    return lines


def result_rows(result: FileEvaluation, categories: dict[int, str]) -> list[dict[str, object]]:
    """One row per class (objects, APg %), then one of all classes with mAPg, detection mAP
    and AP50 and top-1 grasp success (%)."""
    ev = result.evaluation
    rows: list[dict[str, object]] = [
        {"class": categories[c], "n_gt": ev.n_ground_truth[c], "apg_pct": round(100 * ap, 1)}
        for c, ap in ev.ap_per_class.items()]
    rows.append({"class": "all", "n_gt": sum(ev.n_ground_truth.values()),
                 "apg_pct": round(100 * ev.mapg, 1),
                 "detection_map_pct": round(100 * ev.detection_map, 1),
                 "detection_ap50_pct": round(100 * ev.detection_ap50, 1),
                 "top1_grasp_pct": round(100 * ev.top1_grasp_success, 1)})
    return rows


def markdown(result: FileEvaluation, categories: dict[int, str]) -> str:
    """APg per class and the summary metrics as Markdown tables, then the top-1 outcomes and
    orientation errors as :func:`report_lines` has them."""
    ev = result.evaluation
    per_class = markdown_table(["class", "objects", "APg (%)"],
                               [[categories[c], ev.n_ground_truth[c], f"{100 * ap:.1f}"]
                                for c, ap in ev.ap_per_class.items()])
    summary = markdown_table(["metric", "%"], [
        ["mAPg", f"{100 * ev.mapg:.1f}"],
        ["detection mAP (COCO AP@[.5:.95])", f"{100 * ev.detection_map:.1f}"],
        ["detection AP50", f"{100 * ev.detection_ap50:.1f}"],
        ["top-1 grasp success (of objects)", f"{100 * ev.top1_grasp_success:.1f}"]])
    lines = report_lines(result, categories)
    return "\n\n".join([lines[0], per_class, summary, *lines[6 + len(ev.ap_per_class):]]) + "\n"


def prediction_panels(dataset: GraspDataset, result: FileEvaluation, n_images: int
                      ) -> list[dict]:
    """Panels for :func:`oognet.data.visualize.save_figure`: the predictions over the first
    ``n_images`` scored images, each labelled with its class and score."""
    index = {im_id: k for k, im_id in enumerate(dataset.image_ids)}
    panels = []
    for im_id, p in list(zip(result.image_ids, result.predictions, strict=True))[:n_images]:
        s = dataset.raw(index[im_id])
        panels.append({"rgb": s["rgb"], "boxes": p.boxes, "grasps": p.grasps,
                       "grasp_object": list(range(len(p.boxes))),
                       "labels": [f"{dataset.categories[int(c)]} {sc:.2f}"
                                  for c, sc in zip(p.labels, p.scores, strict=True)],
                       "title": f"image {im_id}: predictions"})
    return panels
