"""Helpers shared by the importers: corner files, rasterised grasp masks, skip records."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from oognet.data.format import GraspDatasetError
from oognet.metrics.rectangle import corners_to_grasps, grasp_corners


class SkipLog:
    """Collects the entries an importer skipped (``skip_invalid=True``) or raises at once."""

    def __init__(self, skip_invalid: bool) -> None:
        self.skip_invalid = skip_invalid
        self.skipped: list[dict[str, str]] = []

    def bad(self, path: Path, entry: str, reason: str) -> None:
        """Report a malformed entry: raise, or record it when skipping is allowed."""
        if not self.skip_invalid:
            raise GraspDatasetError(f"{path}: {entry}: {reason}")
        self.skipped.append({"file": str(path), "entry": entry, "reason": reason})


def read_corner_file(path: Path, log: SkipLog, tokens_per_line: int = 2) -> np.ndarray:
    """Cornell-style file: four lines ``x y`` per rectangle -> grasps ``(N, 5)``, θ radians."""
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    if len(lines) % 4:
        raise GraspDatasetError(f"{path}: {len(lines)} lines, not 4 corners per rectangle")
    out = []
    for k in range(len(lines) // 4):
        rows = lines[4 * k: 4 * k + 4]
        try:
            pts = np.array([[float(v) for v in r[:tokens_per_line]] for r in rows])
            out.append(corners_to_grasps(pts[None])[0])
        except ValueError as err:
            log.bad(path, f"rectangle {k}", str(err))
    return np.array(out).reshape(-1, 5)


def rectangles_mask(grasps: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Union of the grasp rectangles' pixels; the object mask where a source has none."""
    mask = np.zeros(shape, np.uint8)
    for c in grasp_corners(grasps) if len(grasps) else []:
        cv2.fillPoly(mask, [np.rint(c - 0.5).astype(np.int32)], 1)
    return mask > 0


def centres_on(mask: np.ndarray, grasps: np.ndarray) -> np.ndarray:
    """Which grasp centres (continuous coordinates) fall on the mask."""
    x = np.clip(np.floor(grasps[:, 0]).astype(int), 0, mask.shape[1] - 1)
    y = np.clip(np.floor(grasps[:, 1]).astype(int), 0, mask.shape[0] - 1)
    inside = ((grasps[:, 0] >= 0) & (grasps[:, 0] < mask.shape[1]) & (grasps[:, 1] >= 0)
              & (grasps[:, 1] < mask.shape[0]))
    return inside & mask[y, x]
