"""Grasp predictors of stage 2 (thesis 4.3.3, 4.4): one call from the look-down frame to a
grasp rectangle per detected object, ``predictor(frame, truth) -> list[GraspCandidate]``.

* :class:`GroundTruthRectangles` (``"ground-truth rectangle"``): the scene's annotated
  rectangles of each visible object, the best by :func:`best_rectangle`; grasp execution
  alone;
* :class:`OOGNetPredictor` (``"OOGNet"``): an exported OOGNet (or its checkpoint) loaded with
  :func:`oognet.model.export.load_grasp_detector`;
* :class:`FasterRCNNGRConvNet` (``"Faster R-CNN + GR-ConvNet"``): Table 4.4's combined
  baseline, each detection given the grasp of 4.7.3's association rule, both models loaded
  from the checkpoints ``scripts/table_4_4.py`` keeps.

Rectangles are ``(x, y, w, h, theta)`` in the frame's pixels as the dataset stores them
(:mod:`oognet.data.format`): centre in continuous coordinates (pixel column i spans
[i, i + 1)), w the opening, h the plate height, theta from image +x towards +y (rad).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from oognet.sim.camera import RGBDFrame
from system.grasping.scene import CLASS_NAMES


@dataclass(frozen=True)
class FrameTruth:
    """What the simulator knows about a frame, for :class:`GroundTruthRectangles` and for
    scoring only: each visible object's class, mask and annotated rectangles, by body."""

    classes: dict[int, str]
    masks: dict[int, np.ndarray]
    rectangles: dict[int, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class GraspCandidate:
    """One detected object with its grasp: class name, box x1, y1, x2, y2 (px), rectangle
    ``(5,)`` (``None`` when the predictor has no grasp for it) and score."""

    class_name: str
    box: tuple[float, float, float, float]
    grasp: np.ndarray | None
    score: float = 1.0


class GraspPredictor(Protocol):
    """Stage 2's grasp network; ``name`` goes into table rows."""

    name: str

    def __call__(self, frame: RGBDFrame, truth: FrameTruth) -> list[GraspCandidate]: ...


def mask_box(mask: np.ndarray) -> tuple[float, float, float, float]:
    """The mask's box x1, y1, x2, y2 in continuous pixel coordinates."""
    rows, cols = np.nonzero(mask)
    return (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))


def best_rectangle(rectangles: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    """The annotated rectangle taken as "the" ground truth: the one whose centre is nearest
    the mask's centroid (eq. 4.3, here in continuous coordinates), so that the grasp is
    closest to the visible middle of the object; ties go to the annotator's order (most
    balanced contacts first). ``None`` when there is none."""
    if len(rectangles) == 0:
        return None
    rows, cols = np.nonzero(mask)
    centre = np.array([cols.mean() + 0.5, rows.mean() + 0.5])
    return np.asarray(rectangles[int(np.argmin(np.linalg.norm(rectangles[:, :2] - centre,
                                                                  axis=1)))], dtype=float)


class GroundTruthRectangles:
    """The scene's annotated rectangles (grasp execution alone, no network)."""

    name = "ground-truth rectangle"

    def __call__(self, frame: RGBDFrame, truth: FrameTruth) -> list[GraspCandidate]:
        return [GraspCandidate(truth.classes[b], mask_box(m),
                               best_rectangle(truth.rectangles.get(b, np.zeros((0, 5))), m))
                for b, m in truth.masks.items() if m.any()]


def existing_file(path: str | os.PathLike[str], what: str, hint: str) -> Path:
    """``path`` as a Path if it is a file, else ``FileNotFoundError`` naming it."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{what} {p} not found ({hint})")
    return p


class OOGNetPredictor:
    """OOGNet (4.4) on the frame's RGB and depth: every detection with its one grasp."""

    name = "OOGNet"

    def __init__(self, path: str | os.PathLike[str], device: str = "cpu",
                 min_score: float = 0.5) -> None:
        from oognet.model.export import load_grasp_detector  # only this predictor needs it

        p = existing_file(path, "OOGNet model file",
                          "an exported program or checkpoint of train.py experiment=oognet*, "
                          "e.g. a run's oognet.torchscript.pt or oognet.pt")
        self.detector = load_grasp_detector(p, device, min_score)

    def __call__(self, frame: RGBDFrame, truth: FrameTruth) -> list[GraspCandidate]:
        return [GraspCandidate(o.class_name, o.box, np.asarray(o.grasp, dtype=float), o.score)
                for o in self.detector(frame.rgb, frame.depth_m)]


class FasterRCNNGRConvNet:
    """Faster R-CNN on RGB + GR-ConvNet on RGB-D (Table 4.4), grasps associated with the
    detections by 4.7.3's rule (score > 0.25, centre nearest the box centre); a detection
    the rule leaves without a grasp is reported with ``grasp=None``.

    Parameters
    ----------
    detector_path, grasp_path : str or PathLike
        The checkpoints of ``scripts/table_4_4.py`` (``detector.pt`` and the GR-ConvNet's
        ``<key>.pt`` of its checkpoint folder: ``spec`` and ``state_dict``).
    class_names : sequence of str
        Names of the detector's labels 1..K (default the generator's 17 classes in order).
    """

    name = "Faster R-CNN + GR-ConvNet"

    def __init__(self, detector_path: str | os.PathLike[str],
                 grasp_path: str | os.PathLike[str],
                 class_names: Sequence[str] | None = None, min_score: float = 0.5) -> None:
        import torch  # the baselines' modules load only when this predictor is used

        from oognet.baselines.detector import DETECTOR_PROFILES, faster_rcnn
        from oognet.evaluation.true_boxes import load_grconvnet

        hint = "a checkpoint scripts/table_4_4.py keeps in its --checkpoint-dir"
        det = existing_file(detector_path, "Faster R-CNN checkpoint", hint)
        grasp = existing_file(grasp_path, "GR-ConvNet checkpoint", hint)
        payload = torch.load(det, map_location="cpu", weights_only=True)
        spec = payload["spec"]
        options = {k: spec[k] for k in DETECTOR_PROFILES[spec["backbone"]] if k in spec}
        self.detector = faster_rcnn(int(spec["num_classes"]), spec["backbone"],
                                    pretrained=False, **options)
        self.detector.load_state_dict(payload["state_dict"])
        self.detector.eval()
        self.grasp_model, self.grasp_spec = load_grconvnet(grasp)
        self.class_names = list(class_names or CLASS_NAMES)
        self.min_score = min_score

    def __call__(self, frame: RGBDFrame, truth: FrameTruth) -> list[GraspCandidate]:
        from oognet.baselines.association import associate
        from oognet.baselines.common import predict_grasps
        from oognet.baselines.detector import detect
        from oognet.model.export import detector_inputs

        rgb, depth3 = detector_inputs(frame.rgb, frame.depth_m)
        sample = {"rgb": rgb, "depth3": depth3}
        det = detect(self.detector, [sample])[0]
        keep = det["scores"] >= self.min_score
        boxes, labels, scores = (det[k][keep].numpy() for k in ("boxes", "labels", "scores"))
        grasps, grasp_scores = predict_grasps(self.grasp_model, [sample],
                                              self.grasp_spec["modality"],
                                              int(self.grasp_spec["input_size"]))[0]
        paired = associate(boxes, labels, scores, grasps, grasp_scores)
        by_box = {tuple(b): g for b, g in zip(paired.boxes.tolist(), paired.grasps, strict=True)}
        return [GraspCandidate(self.class_names[int(lab) - 1], tuple(float(v) for v in b),
                               by_box.get(tuple(b.tolist())), float(s))
                for b, lab, s in zip(boxes, labels, scores, strict=True)]
