"""On-disk format of the multi-object grasp dataset (thesis 4.6.1), COCO-style.

Layout of a dataset folder::

    annotations.json      COCO: images, categories, annotations (+ "grasps" per annotation)
    rgb/NNNNNN.png        8-bit RGB
    depth/NNNNNN.npy      float32 depth in metres, holes kept as NaN (absent for RGB-only sets)

Each annotation is one object instance: ``bbox`` ``[x, y, w, h]`` px of its visible part,
``segmentation`` as COCO RLE, ``category_id`` and ``grasps``: a list of rectangles
``[x_px, y_px, w_px, h_px, theta_deg]`` (Fig. 4.4; θ from the image +x axis towards +y, i.e.
clockwise on screen, in degrees on disk and radians in memory). A grasp belongs to the
annotation it is listed in; that is the object-grasp affiliation of 4.6.1.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from pycocotools import mask as mask_utils

ANNOTATIONS_FILE = "annotations.json"
FORMAT_NAME = "oognet-grasp-coco/1"
GRASP_FIELDS = ("x_px", "y_px", "w_px", "h_px", "theta_deg")


class GraspDatasetError(ValueError):
    """A malformed dataset; the message names the file and the annotation or image id."""


def encode_mask(mask: np.ndarray) -> dict[str, Any]:
    """Boolean ``(H, W)`` mask -> COCO RLE with a JSON-able ``counts`` string."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(s) for s in rle["size"]], "counts": rle["counts"].decode("ascii")}


def decode_mask(rle: dict[str, Any]) -> np.ndarray:
    """COCO RLE -> boolean ``(H, W)`` mask."""
    with warnings.catch_warnings():  # pycocotools 2.0.11 trips numpy 2's __array__ copy warning
        warnings.simplefilter("ignore", DeprecationWarning)
        return mask_utils.decode({"size": rle["size"],
                                  "counts": rle["counts"].encode("ascii")}) > 0


def mask_bbox_xywh(mask: np.ndarray) -> list[float]:
    """Extent of a mask as COCO ``[x, y, w, h]`` (pixel edges: a 1-pixel mask has w = h = 1)."""
    return [float(v) for v in mask_utils.toBbox(mask_utils.encode(
        np.asfortranarray(mask.astype(np.uint8))))]


def grasps_to_file(grasps_rad: np.ndarray) -> list[list[float]]:
    """``(G, 5)`` grasps with θ in radians -> rows with θ in degrees, as stored."""
    g = np.asarray(grasps_rad, dtype=np.float64).reshape(-1, 5)
    return [[*map(float, r[:4]), math.degrees(float(r[4]))] for r in g]


def grasps_from_file(rows: list[list[float]]) -> np.ndarray:
    """Stored rows -> ``(G, 5)`` float array with θ in radians."""
    g = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    g[:, 4] = np.radians(g[:, 4])
    return g


def validate(coco: dict[str, Any], root: Path) -> None:
    """Raise :class:`GraspDatasetError` on the first malformed entry; drop nothing.

    Checked: every annotation's image and category exist (a grasp always has an object),
    boxes are positive and inside the image, masks are non-empty and of the image's size,
    grasps have 5 finite values with w, h > 0 and a centre inside the image, and the image
    (and depth) files exist.
    """
    src = root / ANNOTATIONS_FILE
    images = {im["id"]: im for im in coco["images"]}
    cats = {c["id"] for c in coco["categories"]}
    for im in coco["images"]:
        for key in ("file_name", "depth_file"):
            if im.get(key) and not (root / im[key]).is_file():
                raise GraspDatasetError(f"{src}: image {im['id']}: missing file {root / im[key]}")
    for ann in coco["annotations"]:
        where = f"{src}: annotation {ann.get('id')}"
        im = images.get(ann.get("image_id"))
        if im is None:
            raise GraspDatasetError(f"{where}: object on unknown image {ann.get('image_id')}")
        if ann.get("category_id") not in cats:
            raise GraspDatasetError(f"{where}: unknown category {ann.get('category_id')}")
        x, y, w, h = ann["bbox"]
        if not (w > 0 and h > 0):
            raise GraspDatasetError(f"{where}: box has w or h <= 0: {ann['bbox']}")
        if x < 0 or y < 0 or x + w > im["width"] or y + h > im["height"]:
            raise GraspDatasetError(f"{where}: box {ann['bbox']} outside the "
                                    f"{im['width']}x{im['height']} image")
        seg = ann.get("segmentation")
        if not isinstance(seg, dict) or list(seg.get("size", [])) != [im["height"], im["width"]]:
            raise GraspDatasetError(f"{where}: segmentation is not an RLE of the image's size")
        if mask_utils.area({"size": seg["size"], "counts": seg["counts"].encode("ascii")}) == 0:
            raise GraspDatasetError(f"{where}: empty mask: its grasps would have no object")
        for k, g in enumerate(ann.get("grasps", [])):
            if len(g) != 5 or not all(math.isfinite(v) for v in g):
                raise GraspDatasetError(f"{where}: grasp {k} is not 5 finite numbers: {g}")
            if g[2] <= 0 or g[3] <= 0:
                raise GraspDatasetError(f"{where}: grasp {k} has w or h <= 0: {g}")
            if not (0 <= g[0] < im["width"] and 0 <= g[1] < im["height"]):
                raise GraspDatasetError(f"{where}: grasp {k} centre outside the image: {g}")


def load_annotations(root: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and validate ``annotations.json`` of a dataset folder."""
    root = Path(root)
    path = root / ANNOTATIONS_FILE
    if not path.is_file():
        raise GraspDatasetError(f"{path}: no annotations file")
    coco = json.loads(path.read_text())
    validate(coco, root)
    return coco


def load_depth_m(path: Path) -> np.ndarray:
    """Depth in metres, NaN where the sensor saw nothing."""
    return np.load(path).astype(np.float32)


@contextmanager
def _atomic_dir(target: Path, overwrite: bool) -> Iterator[Path]:
    """Yield a temporary sibling folder; rename it to ``target`` only if the block succeeds."""
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; pass overwrite=True to replace it")
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.replace(target, old / "data")
            os.replace(tmp, target)
            shutil.rmtree(old)
        else:
            os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


class DatasetWriter:
    """Write a dataset folder atomically: it is built in a hidden temp folder beside ``root``
    and renamed into place when the ``with`` block ends without error (and the result
    validates); on an error or interrupt the temp folder is removed and ``root`` is untouched.
    Use as ``with DatasetWriter(root, categories) as w: ...``."""

    def __init__(self, root: str | os.PathLike[str], categories: list[str],
                 info: dict[str, Any] | None = None, overwrite: bool = False) -> None:
        self.root = Path(root)
        self.overwrite = overwrite
        self.coco: dict[str, Any] = {
            "info": {"format": FORMAT_NAME, "grasp_fields": list(GRASP_FIELDS),
                     "theta": "degrees from image +x towards +y (clockwise on screen)",
                     "depth": "metres, float32 .npy, NaN = hole", **(info or {})},
            "images": [], "annotations": [],
            "categories": [{"id": i + 1, "name": n} for i, n in enumerate(categories)],
        }
        self._ctx: Any = None
        self.tmp: Path | None = None

    def __enter__(self) -> DatasetWriter:
        self._ctx = _atomic_dir(self.root, self.overwrite)
        self.tmp = self._ctx.__enter__()
        (self.tmp / "rgb").mkdir()
        (self.tmp / "depth").mkdir()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: Any) -> bool | None:
        if exc_type is None:
            try:
                self.flush()
            except BaseException as err:
                self._ctx.__exit__(type(err), err, err.__traceback__)
                raise
        return self._ctx.__exit__(exc_type, exc, tb)

    def flush(self) -> None:
        """Write and validate ``annotations.json`` in the temp folder (still not in place)."""
        assert self.tmp is not None, "use DatasetWriter as a context manager"
        (self.tmp / ANNOTATIONS_FILE).write_text(json.dumps(self.coco))
        validate(self.coco, self.tmp)

    def add_image(self, rgb: np.ndarray, depth_m: np.ndarray | None = None,
                  **extra: Any) -> int:
        """Store an ``(H, W, 3)`` uint8 image and optional ``(H, W)`` depth; returns its id."""
        assert self.tmp is not None, "use DatasetWriter as a context manager"
        image_id = len(self.coco["images"]) + 1
        name = f"{image_id:06d}"
        Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8)).save(
            self.tmp / "rgb" / f"{name}.png")
        entry = {"id": image_id, "file_name": f"rgb/{name}.png", "depth_file": None,
                 "height": int(rgb.shape[0]), "width": int(rgb.shape[1]), **extra}
        if depth_m is not None:
            np.save(self.tmp / "depth" / f"{name}.npy", depth_m.astype(np.float32))
            entry["depth_file"] = f"depth/{name}.npy"
        self.coco["images"].append(entry)
        return image_id

    def add_object(self, image_id: int, category_id: int, mask: np.ndarray,
                   grasps_rad: np.ndarray, **extra: Any) -> int:
        """Store one object (its visible mask and its grasps, θ in radians); returns its id."""
        ann_id = len(self.coco["annotations"]) + 1
        bbox = mask_bbox_xywh(mask)
        self.coco["annotations"].append({
            "id": ann_id, "image_id": image_id, "category_id": int(category_id),
            "bbox": bbox, "area": float(mask.sum()), "iscrowd": 0,
            "segmentation": encode_mask(mask), "grasps": grasps_to_file(grasps_rad), **extra})
        return ann_id
