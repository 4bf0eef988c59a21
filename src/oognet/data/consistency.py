"""Consistency check of a generated dataset against its own masks: every box is its mask's
extent and every grasp centre lies on its object's mask."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from oognet.data.format import GraspDatasetError, decode_mask, load_annotations, mask_bbox_xywh


def check_consistency(root: str | os.PathLike[str]) -> dict[str, int]:
    """Raise :class:`GraspDatasetError` unless every grasp centre lies on its object's mask,
    every box equals its mask's extent and every object has grasps (so every grasp is
    affiliated to an object that exists). Returns counts of images, objects and grasps."""
    coco = load_annotations(root)  # validates references, sizes and files
    src = Path(root) / "annotations.json"
    n_grasps = 0
    for a in coco["annotations"]:
        mask = decode_mask(a["segmentation"])
        if not np.allclose(mask_bbox_xywh(mask), a["bbox"]):
            raise GraspDatasetError(f"{src}: annotation {a['id']}: bbox {a['bbox']} is not the "
                                    f"mask extent {mask_bbox_xywh(mask)}")
        if not a["grasps"]:
            raise GraspDatasetError(f"{src}: annotation {a['id']}: object without grasps")
        for k, g in enumerate(a["grasps"]):
            x, y = int(np.floor(g[0])), int(np.floor(g[1]))
            if not mask[y, x]:
                raise GraspDatasetError(f"{src}: annotation {a['id']}: grasp {k} centre "
                                        f"({g[0]:.1f}, {g[1]:.1f}) is off the object's mask")
        n_grasps += len(a["grasps"])
    return {"images": len(coco["images"]), "objects": len(coco["annotations"]),
            "grasps": n_grasps}
