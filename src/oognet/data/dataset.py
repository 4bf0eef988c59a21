"""Torch ``Dataset`` over a grasp dataset folder, loading as thesis 4.6.2 prescribes."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image
from torch.utils.data import Dataset

from oognet.data.format import decode_mask, grasps_from_file, load_annotations, load_depth_m

Sample = dict[str, Any]


def depth_to_3channel(depth_m: np.ndarray) -> np.ndarray:
    """4.6.2: NaN -> 0, then grey to RGB, rescaled to 0-255 by the image's largest depth.

    ``(H, W)`` metres -> ``(H, W, 3)`` uint8. Holes stay 0 (black).
    """
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    top = float(d.max())
    grey = np.zeros_like(d) if top <= 0 else d / top * 255.0
    return np.repeat(np.round(grey).astype(np.uint8)[..., None], 3, axis=-1)


def _target(anns: list[dict[str, Any]], height: int, width: int) -> dict[str, torch.Tensor]:
    """torchvision detection target (boxes x1y1x2y2 px, labels, masks) plus ``grasps`` (G, 5)
    with θ in radians and ``grasp_object`` (G,), the index of each grasp's object."""
    boxes = [[a["bbox"][0], a["bbox"][1], a["bbox"][0] + a["bbox"][2],
              a["bbox"][1] + a["bbox"][3]] for a in anns]
    grasps = [grasps_from_file(a["grasps"]) for a in anns]
    masks = np.zeros((len(anns), height, width), dtype=np.uint8)
    for k, a in enumerate(anns):
        masks[k] = decode_mask(a["segmentation"])
    return {
        "boxes": torch.tensor(boxes, dtype=torch.float32).reshape(-1, 4),
        "labels": torch.tensor([a["category_id"] for a in anns], dtype=torch.int64),
        "masks": torch.from_numpy(masks),
        "grasps": torch.from_numpy(np.concatenate([np.zeros((0, 5)), *grasps])).float(),
        "grasp_object": torch.tensor(
            [k for k, g in enumerate(grasps) for _ in range(len(g))], dtype=torch.int64),
        "ann_ids": torch.tensor([a["id"] for a in anns], dtype=torch.int64),
    }


class GraspDataset(Dataset[Sample]):
    """Samples ``{"rgb", "depth3", "depth_m", "target", "image_id"}``.

    ``rgb`` and ``depth3`` are uint8 ``(3, H, W)`` tensors in 0-255 (4.6.2, the two inputs of
    OOGNet's parallel backbones, 4.4.1); ``depth_m`` is float32 ``(H, W)`` metres with holes 0.
    RGB-only datasets (VMRD) give all-zero depth. ``transform`` (e.g. augmentation) receives
    and returns the numpy sample before conversion to tensors.
    """

    def __init__(self, root: str | os.PathLike[str], image_ids: list[int] | None = None,
                 transform: Callable[[Sample, int], Sample] | None = None) -> None:
        self.root = Path(root)
        self.coco = load_annotations(self.root)
        self.categories = {c["id"]: c["name"] for c in self.coco["categories"]}
        self._images = {im["id"]: im for im in self.coco["images"]}
        self.image_ids = list(self._images) if image_ids is None else list(image_ids)
        self._anns: dict[int, list[dict[str, Any]]] = {i: [] for i in self._images}
        for a in self.coco["annotations"]:
            self._anns[a["image_id"]].append(a)
        self.transform = transform

    def __len__(self) -> int:
        return len(self.image_ids)

    def image_info(self, index: int) -> dict[str, Any]:
        """The COCO ``images`` entry of sample ``index``."""
        return self._images[self.image_ids[index]]

    def target(self, index: int) -> dict[str, np.ndarray]:
        """The stored (un-augmented) target of sample ``index`` as numpy, from the annotations
        alone: no image is read (the masks take the image size the annotations declare, which
        the format checks against each segmentation)."""
        im = self.image_info(index)
        t = _target(self._anns[im["id"]], int(im["height"]), int(im["width"]))
        return {k: v.numpy() for k, v in t.items()}

    def raw(self, index: int) -> Sample:
        """The stored sample as numpy: rgb (H, W, 3) uint8, depth_m (H, W) with NaN, target."""
        im = self.image_info(index)
        with Image.open(self.root / im["file_name"]) as f:
            rgb = np.asarray(f.convert("RGB"))
        h, w = rgb.shape[:2]
        depth = (load_depth_m(self.root / im["depth_file"]) if im.get("depth_file")
                 else np.full((h, w), np.nan, dtype=np.float32))
        t = _target(self._anns[im["id"]], h, w)
        return {"rgb": rgb, "depth_m": depth, "image_id": im["id"],
                "target": {k: v.numpy() for k, v in t.items()}}

    def __getitem__(self, index: int) -> Sample:
        s = self.raw(index)
        if self.transform is not None:
            s = self.transform(s, index)
        depth_m = np.nan_to_num(s["depth_m"], nan=0.0)  # 4.6.2: NaN -> 0
        return {
            "rgb": torch.from_numpy(np.ascontiguousarray(s["rgb"].transpose(2, 0, 1))),
            "depth3": torch.from_numpy(
                np.ascontiguousarray(depth_to_3channel(depth_m).transpose(2, 0, 1))),
            "depth_m": torch.from_numpy(depth_m.astype(np.float32)),
            "image_id": s["image_id"],
            "target": {k: torch.as_tensor(v) for k, v in s["target"].items()},
        }
