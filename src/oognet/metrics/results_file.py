"""Predictions files and dataset ground truth as inputs of :func:`oognet.metrics.mapg.evaluate`.

A predictions file is the COCO results format plus one grasp per detection::

    [{"image_id": 3, "category_id": 5, "bbox": [x, y, w, h], "score": 0.93,
      "grasp": [x_px, y_px, w_px, h_px, theta_deg]}, ...]

``bbox`` is COCO ``x, y, w, h`` in pixels; ``grasp`` follows the dataset's convention (θ in
degrees from the image +x axis towards +y). Images of the dataset without detections count
with no detections.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from oognet.data.format import GraspDatasetError, grasps_from_file
from oognet.metrics.mapg import GroundTruth, Predictions


def ground_truth(coco: dict[str, Any], image_ids: list[int]) -> list[GroundTruth]:
    """Per image (in ``image_ids`` order): boxes x1y1x2y2, labels and each object's grasps."""
    by_image: dict[int, list[dict[str, Any]]] = {i: [] for i in image_ids}
    for a in coco["annotations"]:
        if a["image_id"] in by_image:
            by_image[a["image_id"]].append(a)
    sizes = {im["id"]: (im["height"], im["width"]) for im in coco["images"]}
    out = []
    for i in image_ids:
        anns = by_image[i]
        boxes = np.array([[a["bbox"][0], a["bbox"][1], a["bbox"][0] + a["bbox"][2],
                           a["bbox"][1] + a["bbox"][3]] for a in anns], float).reshape(-1, 4)
        out.append(GroundTruth(boxes=boxes, labels=np.array([a["category_id"] for a in anns]),
                               grasps=[grasps_from_file(a["grasps"]) for a in anns],
                               image_size=sizes[i]))
    return out


def load_predictions(path: str | os.PathLike[str], image_ids: list[int],
                     dataset_image_ids: set[int] | None = None) -> tuple[list[Predictions], int]:
    """Read a predictions file for the evaluated ``image_ids``.

    Entries for other images of the dataset (``dataset_image_ids``, e.g. the training split)
    are left out and counted (second return value); entries for images the dataset does not
    have, or with malformed boxes / grasps, raise, naming the entry.
    """
    path = Path(path)
    entries = json.loads(path.read_text())
    rows: dict[int, list[dict[str, Any]]] = {i: [] for i in image_ids}
    known = set(image_ids) | (dataset_image_ids or set())
    n_other = 0
    for k, e in enumerate(entries):
        if e.get("image_id") not in known:
            raise GraspDatasetError(f"{path}: entry {k}: image {e.get('image_id')} is not in "
                                    "the dataset")
        g, b = e.get("grasp", []), e.get("bbox", [])
        if len(g) != 5 or not all(map(math.isfinite, g)) or g[2] <= 0 or g[3] <= 0:
            raise GraspDatasetError(f"{path}: entry {k}: grasp must be 5 finite numbers with "
                                    f"w, h > 0, got {g}")
        if len(b) != 4 or b[2] <= 0 or b[3] <= 0:
            raise GraspDatasetError(f"{path}: entry {k}: bbox must be [x, y, w, h], w, h > 0")
        if e["image_id"] in rows:
            rows[e["image_id"]].append(e)
        else:
            n_other += 1
    out = []
    for i in image_ids:
        r = rows[i]
        boxes = np.array([[e["bbox"][0], e["bbox"][1], e["bbox"][0] + e["bbox"][2],
                           e["bbox"][1] + e["bbox"][3]] for e in r], float).reshape(-1, 4)
        out.append(Predictions(boxes=boxes, labels=np.array([e["category_id"] for e in r]),
                               scores=np.array([e["score"] for e in r], float),
                               grasps=grasps_from_file([e["grasp"] for e in r])))
    return out, n_other
