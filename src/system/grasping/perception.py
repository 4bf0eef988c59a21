"""Target perception of a grasp trial (thesis 4.3.2-4.3.3): each object's mask and class in a
camera frame, the target chosen among them, its centroid (eq. 4.3) and, with the depth
there, its 3-D point in the base frame (eq. 4.4).

Two sources of masks and classes, behind one call ``perception(frame, scene)``:

* :class:`DetectorPerception` (``"Mask R-CNN"``): an :class:`oognet.detection.ObjectDetector`
  on the RGB image, e.g. loaded from a checkpoint with :meth:`DetectorPerception.from_path`;
* :class:`SimulatorTruth` (``"simulator-truth"``): pybullet's segmentation buffer and the
  scene's record of each body's class, to isolate the later stages; every table row that
  uses it carries :data:`SIMULATOR_TRUTH` in its name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from oognet.detection import ObjectDetector, load_object_detector, object_centroids
from oognet.sim.camera import RGBDFrame
from oognet.sim.generate import MIN_VISIBLE_PX
from system.grasping.scene import GraspScene
from system.robot.camera import camera_to_base, pixel_to_camera

SIMULATOR_TRUTH = "simulator-truth"
MIN_TARGET_IOU = 0.5  # the simulated subject picks a detection only if it covers the target
DEPTH_WINDOW_PX = 2  # depth of the centroid: the mask's valid depths within +-2 px of it


@dataclass(frozen=True)
class PerceivedObject:
    """One object in a frame: its class name, visible mask ``(H, W)`` bool and score."""

    class_name: str
    mask: np.ndarray
    score: float = 1.0


class Perception(Protocol):
    """Masks and classes of the objects in a frame; ``name`` goes into table rows."""

    name: str

    def __call__(self, frame: RGBDFrame, scene: GraspScene) -> list[PerceivedObject]: ...


class SimulatorTruth:
    """Masks from pybullet's segmentation buffer, classes from the scene's record; objects
    with fewer than the generator's :data:`~oognet.sim.generate.MIN_VISIBLE_PX` visible
    pixels are not reported (the dataset does not annotate them either)."""

    name = SIMULATOR_TRUTH

    def __call__(self, frame: RGBDFrame, scene: GraspScene) -> list[PerceivedObject]:
        return [PerceivedObject(scene.objects[b].class_name, m)
                for b, m in scene.masks(frame).items() if m.sum() >= MIN_VISIBLE_PX]


class DetectorPerception:
    """An :class:`~oognet.detection.ObjectDetector` (Mask R-CNN, 4.3.2) on the frame's RGB."""

    name = "Mask R-CNN"

    def __init__(self, detector: ObjectDetector) -> None:
        self.detector = detector

    @classmethod
    def from_path(cls, path: str | os.PathLike[str], device: str = "cpu",
                  min_score: float = 0.5) -> DetectorPerception:
        """Load the detector file written by :func:`oognet.detection.save_maskrcnn`; a
        missing file raises ``FileNotFoundError`` naming it."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"object detector checkpoint {path} not found (a Mask "
                                    f"R-CNN file written by oognet.detection.save_maskrcnn, "
                                    f"e.g. a run's maskrcnn.pt)")
        return cls(load_object_detector(path, device, min_score))

    def __call__(self, frame: RGBDFrame, scene: GraspScene) -> list[PerceivedObject]:
        return [PerceivedObject(d.class_name, d.mask, d.score) for d in self.detector(frame.rgb)]


def select_target(found: list[PerceivedObject], target_mask: np.ndarray,
                  min_iou: float = MIN_TARGET_IOU) -> PerceivedObject | None:
    """The object the subject selects (the P300 choice of 4.3.2, simulated): the one whose
    mask overlaps the target's true visible mask most (intersection over union), if that is
    at least ``min_iou``; ``None`` if no reported object covers the target."""
    best, best_iou = None, 0.0
    for obj in found:
        union = np.logical_or(obj.mask, target_mask).sum()
        iou = np.logical_and(obj.mask, target_mask).sum() / union if union else 0.0
        if iou > best_iou:
            best, best_iou = obj, iou
    return best if best_iou >= min_iou else None


@dataclass(frozen=True)
class Centroid:
    """A mask's centroid ``(u, v)`` in pixel indices (eq. 4.3), the depth there (m, along
    the optical axis) and the point in the base frame (eq. 4.4)."""

    u_px: float
    v_px: float
    depth_m: float
    point_m: np.ndarray


def mask_depth_m(mask: np.ndarray, depth_m: np.ndarray, u_px: float, v_px: float,
                 window_px: int = DEPTH_WINDOW_PX) -> float:
    """The depth of a mask at pixel ``(u, v)``: the median of the mask's valid (non-NaN)
    depths within ``window_px`` of it, else of all the mask's valid depths (the centroid of
    a ring-shaped mask may fall off it); NaN if the mask has none."""
    h, w = mask.shape
    r, c = int(round(v_px)), int(round(u_px))
    r0, r1, c0, c1 = max(r - window_px, 0), min(r + window_px + 1, h), max(c - window_px, 0), \
        min(c + window_px + 1, w)
    near = depth_m[r0:r1, c0:c1][mask[r0:r1, c0:c1]]
    near = near[np.isfinite(near)]
    if near.size:
        return float(np.median(near))
    every = depth_m[mask]
    every = every[np.isfinite(every)]
    return float(np.median(every)) if every.size else float("nan")


def centroid_point(mask: np.ndarray, frame: RGBDFrame, camera_in_base: np.ndarray
                   ) -> Centroid | None:
    """eq. 4.3's centroid of ``mask``, its depth in ``frame`` (:func:`mask_depth_m`) and the
    point ``R p' + c`` in the base frame (eq. 4.4, ``camera_in_base`` from the FK of link 5);
    ``None`` for an empty mask or one without a valid depth."""
    if not mask.any():
        return None
    u, v = object_centroids(mask[None])[0]
    depth = mask_depth_m(mask, frame.depth_m, u, v)
    if not np.isfinite(depth):
        return None
    point = camera_to_base(pixel_to_camera(u, v, depth), camera_in_base)
    return Centroid(float(u), float(v), depth, point)
