"""VMRD (Zhang et al. 2019) -> our format, RGB only (the no-depth mode: no depth files).

Source layout (PASCAL VOC style): ``JPEGImages/<id>.jpg``, ``Annotations/<id>.xml`` with
``<object>`` entries (``name``, ``index``, ``bndbox`` with 1-based inclusive ``xmin ymin xmax
ymax``) and ``Grasps/<id>.txt`` with lines ``x1 y1 x2 y2 x3 y3 x4 y4 <object index> [...]``
(Cornell corner order). Extra tokens after the object index are kept per grasp in
``grasp_extra``. VMRD has no masks: the mask is the box (``mask_source: "box"``).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from PIL import Image

from bcirun.progress import progress_bar
from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.data.importers.common import SkipLog
from oognet.metrics.rectangle import corners_to_grasps


def _objects(xml_path: Path) -> list[dict]:
    """``[{"name", "index", "box": (x1, y1, x2, y2) continuous px}]`` from a VOC file."""
    objs = []
    for o in ET.parse(xml_path).getroot().iter("object"):
        bb = o.find("bndbox")
        index = o.findtext("index")
        if bb is None or index is None:
            raise GraspDatasetError(f"{xml_path}: object without bndbox or index")
        x1, y1, x2, y2 = (float(bb.findtext(k)) for k in ("xmin", "ymin", "xmax", "ymax"))
        objs.append({"name": o.findtext("name"), "index": int(index),
                     "box": (x1 - 1, y1 - 1, x2, y2)})  # VOC 1-based inclusive -> edges
    return objs


def import_vmrd(src: str | os.PathLike[str], out: str | os.PathLike[str],
                skip_invalid: bool = False, overwrite: bool = False) -> list[dict[str, str]]:
    """Convert; returns the skipped entries (empty unless ``skip_invalid``)."""
    src = Path(src)
    log = SkipLog(skip_invalid)
    xmls = sorted((src / "Annotations").glob("*.xml"))
    if not xmls:
        raise GraspDatasetError(f"{src}: no Annotations/*.xml files")
    parsed = [(x, _objects(x)) for x in xmls]
    names = sorted({o["name"] for _, objs in parsed for o in objs})
    category = {n: k + 1 for k, n in enumerate(names)}
    with DatasetWriter(out, names, info={"source": "vmrd", "depth": "none (RGB only)"},
                       overwrite=overwrite) as w:
        for xml_path, objs in progress_bar(parsed, desc="vmrd"):
            img_path = src / "JPEGImages" / f"{xml_path.stem}.jpg"
            grasp_path = src / "Grasps" / f"{xml_path.stem}.txt"
            for f in (img_path, grasp_path):
                if not f.is_file():
                    raise GraspDatasetError(f"{xml_path}: missing {f}")
            rgb = np.asarray(Image.open(img_path).convert("RGB"))
            by_index: dict[int, list] = {o["index"]: [] for o in objs}
            lines = [ln.split() for ln in grasp_path.read_text().splitlines() if ln.strip()]
            for k, tok in enumerate(lines):
                try:
                    g = corners_to_grasps(np.array(tok[:8], float).reshape(1, 4, 2))[0]
                    owner = int(tok[8])
                except (ValueError, IndexError) as err:
                    log.bad(grasp_path, f"line {k}", f"malformed grasp: {err}")
                    continue
                if owner not in by_index:
                    log.bad(grasp_path, f"line {k}", f"object index {owner} not in {xml_path.name}")
                    continue
                by_index[owner].append((g, tok[9:]))
            image_id = w.add_image(rgb, None, source_file=str(img_path.relative_to(src)))
            for o in objs:
                x1, y1, x2, y2 = (int(round(v)) for v in o["box"])
                h, w_px = rgb.shape[:2]
                if x1 < 0 or y1 < 0 or x2 > w_px or y2 > h or x2 <= x1 or y2 <= y1:
                    raise GraspDatasetError(f"{xml_path}: object index {o['index']}: box "
                                            f"{o['box']} empty or outside the {w_px}x{h} image")
                mask = np.zeros((h, w_px), bool)
                mask[y1:y2, x1:x2] = True
                grasps = np.array([g for g, _ in by_index[o["index"]]]).reshape(-1, 5)
                w.add_object(image_id, category[o["name"]], mask, grasps, mask_source="box",
                             vmrd_index=o["index"],
                             grasp_extra=[e for _, e in by_index[o["index"]]])
        w.coco["info"]["skipped"] = log.skipped
    return log.skipped
