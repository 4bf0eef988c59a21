"""Cornell grasping dataset -> our format.

Source layout: ``<root>/<NN>/pcdXXXXr.png`` (RGB), ``pcdXXXXcpos.txt`` / ``pcdXXXXcneg.txt``
(good / bad rectangles, four ``x y`` corner lines each), and either ``pcdXXXXd.tiff`` (a depth
image, as GG-CNN writes it) or ``pcdXXXX.txt`` (ASCII PCD whose points carry their pixel index
as the last field). One object per image, class ``object``. Cornell has no masks: the mask is
the union of the good rectangles (``mask_source: "grasp_union"``). Bad rectangles are kept in
``negative_grasps``. Depth: the PCD's z (``pcd_unit_m`` metres per unit, Cornell uses mm) or
the tiff as stored (assumed metres unless ``tiff_unit_m`` says otherwise); no point -> NaN.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image

from bcirun.progress import progress_bar
from oognet.data.format import DatasetWriter, GraspDatasetError, grasps_to_file
from oognet.data.importers.common import SkipLog, read_corner_file, rectangles_mask


def read_pcd_depth_m(path: Path, shape: tuple[int, int], unit_m: float) -> np.ndarray:
    """Depth image from an ASCII PCD with fields ``x y z rgb index`` (index = row * W + col)."""
    lines = path.read_text().splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.startswith("DATA")) + 1
    except StopIteration:
        raise GraspDatasetError(f"{path}: no DATA line, not an ASCII PCD file") from None
    depth = np.full(shape, np.nan, np.float32)
    pts = np.array([ln.split() for ln in lines[start:] if ln.strip()], dtype=np.float64)
    if pts.size:
        idx = pts[:, -1].astype(int)
        depth.flat[idx] = pts[:, 2] * unit_m
    return depth


def import_cornell(src: str | os.PathLike[str], out: str | os.PathLike[str],
                   skip_invalid: bool = False, pcd_unit_m: float = 1e-3,
                   tiff_unit_m: float = 1.0, overwrite: bool = False) -> list[dict[str, str]]:
    """Convert; returns the skipped entries (empty unless ``skip_invalid``)."""
    src = Path(src)
    log = SkipLog(skip_invalid)
    rgb_files = sorted(src.glob("*/pcd*r.png"))
    if not rgb_files:
        raise GraspDatasetError(f"{src}: no <NN>/pcdXXXXr.png files")
    with DatasetWriter(out, ["object"], info={"source": "cornell"}, overwrite=overwrite) as w:
        for rgb_path in progress_bar(rgb_files, desc="cornell"):
            stem = rgb_path.name[:-len("r.png")]
            rgb = np.asarray(Image.open(rgb_path).convert("RGB"))
            shape = rgb.shape[:2]
            tiff, pcd = rgb_path.with_name(f"{stem}d.tiff"), rgb_path.with_name(f"{stem}.txt")
            if tiff.is_file():
                depth = np.asarray(Image.open(tiff), np.float32) * tiff_unit_m
                depth = np.where(depth > 0, depth, np.nan).astype(np.float32)
            elif pcd.is_file():
                depth = read_pcd_depth_m(pcd, shape, pcd_unit_m)
            else:
                raise GraspDatasetError(f"{rgb_path}: neither {tiff.name} nor {pcd.name}")
            pos_path = rgb_path.with_name(f"{stem}cpos.txt")
            if not pos_path.is_file():
                raise GraspDatasetError(f"{rgb_path}: missing {pos_path.name}")
            pos = read_corner_file(pos_path, log)
            neg_path = rgb_path.with_name(f"{stem}cneg.txt")
            neg = read_corner_file(neg_path, log) if neg_path.is_file() else np.zeros((0, 5))
            image_id = w.add_image(rgb, depth, source_file=str(rgb_path.relative_to(src)))
            if len(pos) == 0:
                log.bad(pos_path, "file", "no good grasp rectangle: object has no extent")
                continue
            w.add_object(image_id, 1, rectangles_mask(pos, shape), pos,
                         mask_source="grasp_union", negative_grasps=grasps_to_file(neg))
        w.coco["info"]["skipped"] = log.skipped
    return log.skipped
