"""Jacquard -> our format.

Source layout: ``<root>/<object>/<scene>_<object>_RGB.png``, ``..._perfect_depth.tiff`` (float
metres), ``..._mask.png`` (object mask) and ``..._grasps.txt`` with lines ``x;y;θ;w;h`` (pixels,
θ in degrees; same sense as ours, see :mod:`oognet.data.importers`). One object per image,
class ``object``; ``depth="stereo"`` takes ``..._stereo_depth.tiff`` instead.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from PIL import Image

from bcirun.progress import progress_bar
from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.data.importers.common import SkipLog, centres_on


def read_jacquard_grasps(path: Path, log: SkipLog) -> tuple[np.ndarray, list[int]]:
    """``x;y;θ;w;h`` lines -> ``(N, 5)`` with θ in radians and each row's line number; bad
    lines reported."""
    out, line_numbers = [], []
    for k, line in enumerate(ln for ln in path.read_text().splitlines() if ln.strip()):
        try:
            x, y, t, w, h = (float(v) for v in line.split(";"))
        except ValueError:
            log.bad(path, f"line {k}", f"not x;y;theta;w;h: {line!r}")
            continue
        if not (w > 0 and h > 0) or not all(map(math.isfinite, (x, y, t, w, h))):
            log.bad(path, f"line {k}", f"w or h <= 0 or non-finite: {line!r}")
            continue
        out.append([x, y, w, h, math.radians(t)])
        line_numbers.append(k)
    return np.array(out).reshape(-1, 5), line_numbers


def import_jacquard(src: str | os.PathLike[str], out: str | os.PathLike[str],
                    skip_invalid: bool = False, depth: str = "perfect",
                    overwrite: bool = False) -> list[dict[str, str]]:
    """Convert; returns the skipped entries (empty unless ``skip_invalid``)."""
    src = Path(src)
    log = SkipLog(skip_invalid)
    rgb_files = sorted(src.glob("*/*_RGB.png"))
    if not rgb_files:
        raise GraspDatasetError(f"{src}: no <object>/*_RGB.png files")
    with DatasetWriter(out, ["object"], info={"source": "jacquard"}, overwrite=overwrite) as w:
        for rgb_path in progress_bar(rgb_files, desc="jacquard"):
            stem = rgb_path.name[:-len("_RGB.png")]
            files = {k: rgb_path.with_name(f"{stem}_{k}") for k in
                     (f"{depth}_depth.tiff", "mask.png", "grasps.txt")}
            for f in files.values():
                if not f.is_file():
                    raise GraspDatasetError(f"{rgb_path}: missing {f.name}")
            rgb = np.asarray(Image.open(rgb_path).convert("RGB"))
            depth_m = np.asarray(Image.open(files[f"{depth}_depth.tiff"]), np.float32)
            mask = np.asarray(Image.open(files["mask.png"]).convert("L")) > 0
            grasps, line_numbers = read_jacquard_grasps(files["grasps.txt"], log)
            on = centres_on(mask, grasps)
            for k in np.flatnonzero(~on):
                log.bad(files["grasps.txt"], f"line {line_numbers[k]}",
                        "grasp centre off the object mask")
            image_id = w.add_image(rgb, np.where(depth_m > 0, depth_m, np.nan),
                                   source_file=str(rgb_path.relative_to(src)))
            if not mask.any():
                log.bad(files["mask.png"], "mask", "empty object mask")
                continue
            w.add_object(image_id, 1, mask, grasps[on])
        w.coco["info"]["skipped"] = log.skipped
    return log.skipped
