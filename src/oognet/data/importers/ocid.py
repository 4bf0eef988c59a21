"""OCID_grasp -> our format.

Source layout (Ainetter & Fraundorfer 2021): sequences ``<root>/<...>/<seq>/`` holding
``rgb/<name>.png``, ``depth/<name>.png`` (uint16 millimetres, 0 = hole),
``seg_mask_labeled_combi/<name>.png`` (per-pixel class id, 0 = background) and
``Annotations/<name>.txt`` (Cornell-style: four ``x y`` corner lines per rectangle). A grasp
belongs to the class of the segmentation at its centre, as in the authors' loader; a centre on
background is a grasp with no object and is reported. Each class present in the mask is one
object (its pixels are that object's mask). ``class_names`` maps class ids to names
(default ``ocid_<id>``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image

from bcirun.progress import progress_bar
from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.data.importers.common import SkipLog, read_corner_file


def import_ocid_grasp(src: str | os.PathLike[str], out: str | os.PathLike[str],
                      class_names: dict[int, str] | None = None, skip_invalid: bool = False,
                      depth_unit_m: float = 1e-3,
                      overwrite: bool = False) -> list[dict[str, str]]:
    """Convert; returns the skipped entries (empty unless ``skip_invalid``)."""
    src = Path(src)
    log = SkipLog(skip_invalid)
    ann_files = sorted(src.rglob("Annotations/*.txt"))
    if not ann_files:
        raise GraspDatasetError(f"{src}: no <seq>/Annotations/*.txt files")
    samples = []
    for ann in ann_files:
        seq, name = ann.parent.parent, ann.stem + ".png"
        seg = np.asarray(Image.open(seq / "seg_mask_labeled_combi" / name))
        samples.append((ann, seq, name, seg))
    ids = sorted({int(v) for *_, seg in samples for v in np.unique(seg) if v != 0})
    names = {i: (class_names or {}).get(i, f"ocid_{i}") for i in ids}
    category = {i: k + 1 for k, i in enumerate(ids)}
    with DatasetWriter(out, [names[i] for i in ids], info={"source": "ocid_grasp"},
                       overwrite=overwrite) as w:
        for ann, seq, name, seg in progress_bar(samples, desc="ocid_grasp"):
            for sub in ("rgb", "depth"):
                if not (seq / sub / name).is_file():
                    raise GraspDatasetError(f"{ann}: missing {seq / sub / name}")
            rgb = np.asarray(Image.open(seq / "rgb" / name).convert("RGB"))
            depth_mm = np.asarray(Image.open(seq / "depth" / name)).astype(np.float32)
            depth = np.where(depth_mm > 0, depth_mm * depth_unit_m, np.nan).astype(np.float32)
            grasps = read_corner_file(ann, log)
            x = np.clip(np.floor(grasps[:, 0]).astype(int), 0, seg.shape[1] - 1)
            y = np.clip(np.floor(grasps[:, 1]).astype(int), 0, seg.shape[0] - 1)
            owner = seg[y, x].astype(int)
            for k in np.flatnonzero(owner == 0):
                log.bad(ann, f"rectangle {k}", "centre on background: grasp with no object")
            image_id = w.add_image(rgb, depth, source_file=str(ann.relative_to(src)))
            for cls in sorted({int(v) for v in np.unique(seg) if v != 0}):
                w.add_object(image_id, category[cls], seg == cls, grasps[owner == cls])
        w.coco["info"]["skipped"] = log.skipped
    return log.skipped
