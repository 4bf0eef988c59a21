"""Object detection and centroids by Mask R-CNN (thesis 4.3.2, Algorithm 3 line 28): the model,
its training and evaluation (``task: maskrcnn``), and the detector the online system loads.

Shapes: ``N`` images, ``R`` objects of an image, ``H`` x ``W`` the image, ``K`` object classes.

4.3.2: "for each input RGB image, the network predicts the class, bounding box and segmentation
mask for every object"; the centroid of each object is the mean pixel position of its mask
(eq. 4.3), and these centroids are what the P300 selection flashes (Algorithm 3). The model is
torchvision's Mask R-CNN on a ResNet FPN backbone, RGB only:

* ``resnet50``: the layout of ``torchvision.models.detection.maskrcnn_resnet50_fpn`` (same
  modules and state-dict keys), so torchvision's COCO weights load into it; the class-specific
  layers (box classifier and regressor, mask logits) whose shape depends on ``K`` are dropped
  from the COCO file and start fresh.
* ``resnet18``: the same with a ResNet-18 FPN (``resnet_fpn_backbone``), for CPU runs.

Weights come only from local files (``weights_path``): ``weights: coco`` (a Mask R-CNN state
dict) or ``weights: imagenet`` (a ResNet state dict for the backbone). ``pretrained=False`` is
the explicit random start; a missing file raises, there is no fallback.

The thesis does not say how its Mask R-CNN was trained. Here it is fine-tuned on the dataset's
instance masks (4.6.1) with torchvision's reference recipe (SGD, momentum 0.9, weight decay
1e-4), the best epoch chosen by validation mask mAP, and tested on the 20 % test split of 4.6.3
with pycocotools (box and mask AP) and the centroid error.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval
from torch import Tensor, nn
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.ops import FrozenBatchNorm2d, box_iou

from oognet.data.dataset import Sample
from oognet.data.format import encode_mask
from oognet.model.backbone import local_weights_file
from oognet.model.export import load_torch_file
from oognet.training import (
    AtomicCheckpointIO,
    GraspTrainingData,
    atomic_write,
    atomic_write_text,
    build_datamodule,
    cfg_job,
    optimizer_and_schedule,
    write_csv,
)

BACKBONES = ("resnet50", "resnet18")
WEIGHT_KINDS = ("coco", "imagenet")
NORM_LAYERS = {"frozen_bn": FrozenBatchNorm2d, "bn": nn.BatchNorm2d}
# torchvision's file names, for the error messages.
WEIGHT_FILES = {("resnet50", "coco"): "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth",
                ("resnet50", "imagenet"): "resnet50-0676ba61.pth",
                ("resnet18", "imagenet"): "resnet18-f37072fd.pth"}
# Layers whose shape depends on the number of classes: re-initialised when COCO weights load.
CLASS_SPECIFIC = ("roi_heads.box_predictor.", "roi_heads.mask_predictor.mask_fcn_logits.")
CHECKPOINT_FORMAT = "oognet-maskrcnn/1"
MASK_THRESHOLD = 0.5  # mask probability -> pixel of the object (torchvision's convention)


def _weights_file(weights_path: str | os.PathLike[str] | None, backbone: str,
                  weights: str) -> dict[str, Tensor]:
    """The state dict in a local file; the errors say what to put where."""
    name = WEIGHT_FILES.get((backbone, weights))
    if name is None:
        raise ValueError(f"weights={weights!r} is not available for backbone={backbone!r}; "
                         f"available: {sorted(k for k in WEIGHT_FILES if k[0] == backbone)}")
    builder = ("maskrcnn_resnet50_fpn(weights='COCO_V1')" if weights == "coco"
               else f"{backbone}(weights='IMAGENET1K_V1')")
    path = local_weights_file(weights_path, "Mask R-CNN weights", (
        f"Save torchvision's state dict (e.g. {name}: torch.save(torchvision.models"
        f"{'.detection' if weights == 'coco' else ''}.{builder}.state_dict(), path) on a "
        f"machine with internet access) at a local path and pass it as weights_path, or "
        f"pass pretrained=False to start from random weights explicitly."))
    state = load_torch_file(path)
    if not isinstance(state, dict) or not all(isinstance(v, Tensor) for v in state.values()):
        raise ValueError(f"{path}: not a state dict (name -> tensor)")
    return state


def _load_coco(model: MaskRCNN, state: dict[str, Tensor]) -> list[str]:
    """Load a COCO Mask R-CNN state dict except the class-specific layers whose shape differs;
    returns the dropped keys. Any other mismatch raises: the file is not this architecture."""
    own = model.state_dict()
    unexpected = sorted(k for k in set(state) - set(own) if not k.endswith("num_batches_tracked"))
    dropped = sorted(k for k in set(state) & set(own) if state[k].shape != own[k].shape)
    wrong = [k for k in dropped if not k.startswith(CLASS_SPECIFIC)]
    missing = sorted(k for k in set(own) - set(state) if not k.endswith("num_batches_tracked"))
    if unexpected or wrong or missing:
        raise ValueError(f"not a torchvision Mask R-CNN ResNet-50 FPN state dict: unexpected "
                         f"{unexpected[:3]}, missing {missing[:3]}, other shapes {wrong[:3]}")
    model.load_state_dict({k: v for k, v in state.items() if k not in dropped}, strict=False)
    return dropped


def maskrcnn(num_classes: int, backbone: str = "resnet50", pretrained: bool = True,
             weights: str = "coco", weights_path: str | os.PathLike[str] | None = None,
             norm: str | None = None, trainable_layers: int | None = None,
             min_size: int = 480, max_size: int = 640, detections_per_img: int = 100,
             class_names: list[str] | None = None) -> MaskRCNN:
    """Mask R-CNN for ``num_classes`` object classes (+ background), see the module docstring.

    ``norm``: ``"frozen_bn"`` (default with pretrained weights: their statistics are kept, as
    torchvision does) or ``"bn"`` (default for a random start). ``trainable_layers``: ResNet
    stages trained, 0-5 (default 3 with pretrained weights, 5 without, as torchvision).
    ``min_size`` / ``max_size``: torchvision's resize (480 / 640: the Kinect's frames as they
    are). ``detections_per_img``: the most objects returned per image (torchvision's 100).
    The factory arguments (without the weights) are kept in ``model.config`` so that
    :func:`load_maskrcnn` can rebuild the model.
    """
    if not isinstance(num_classes, int) or num_classes < 1:
        raise ValueError(f"num_classes must be a positive int, got {num_classes!r}")
    if backbone not in BACKBONES:
        raise ValueError(f"backbone must be one of {BACKBONES}, got {backbone!r}")
    if not isinstance(pretrained, bool):
        raise TypeError(f"pretrained must be a bool, got {type(pretrained).__name__}")
    if pretrained and weights not in WEIGHT_KINDS:
        raise ValueError(f"weights must be one of {WEIGHT_KINDS}, got {weights!r}")
    if not pretrained and weights_path is not None:
        raise ValueError(f"weights_path={str(weights_path)!r} given with pretrained=False; pass "
                         f"pretrained=True to load it or weights_path=None")
    if class_names is not None and len(class_names) != num_classes:
        raise ValueError(f"class_names has {len(class_names)} names for {num_classes} classes")
    norm = norm or ("frozen_bn" if pretrained else "bn")
    if norm not in NORM_LAYERS:
        raise ValueError(f"norm must be one of {tuple(NORM_LAYERS)}, got {norm!r}")
    trainable_layers = (3 if pretrained else 5) if trainable_layers is None else trainable_layers
    state = _weights_file(weights_path, backbone, weights) if pretrained else None
    fpn = resnet_fpn_backbone(backbone_name=backbone, weights=None, norm_layer=NORM_LAYERS[norm],
                              trainable_layers=trainable_layers)
    if state is not None and weights == "imagenet":
        try:
            fpn.body.load_state_dict({k: v for k, v in state.items() if not k.startswith("fc.")})
        except RuntimeError as err:
            raise ValueError(f"{weights_path}: not a torchvision {backbone} state dict: "
                             f"{err}") from err
    model = MaskRCNN(fpn, num_classes=num_classes + 1, min_size=min_size, max_size=max_size,
                     box_detections_per_img=detections_per_img)
    if state is not None and weights == "coco":
        try:
            _load_coco(model, state)
        except ValueError as err:
            raise ValueError(f"{weights_path}: {err}") from err
    model.config = {"num_classes": num_classes, "backbone": backbone, "norm": norm,
                    "trainable_layers": trainable_layers, "min_size": min_size,
                    "max_size": max_size, "detections_per_img": detections_per_img,
                    "class_names": None if class_names is None else list(class_names)}
    return model


def object_centroids(masks: np.ndarray) -> np.ndarray:
    """eq. 4.3: the centroid ``(X_c, Y_c)`` of each mask, the mean column and row of its pixels.

    ``masks`` ``(R, H, W)`` bool -> ``(R, 2)`` float ``(x, y)`` in pixel indices (the centre of
    pixel (0, 0) is (0, 0), as the camera model's principal point); NaN for an empty mask.
    """
    masks = np.asarray(masks)
    if masks.dtype != bool or masks.ndim != 3:
        raise ValueError(f"masks must be (R, H, W) bool (threshold probabilities first), got "
                         f"{masks.shape} {masks.dtype}")
    n = masks.sum(axis=(1, 2)).astype(float)
    x = masks.sum(axis=1) @ np.arange(masks.shape[2], dtype=float)  # column counts . x
    y = masks.sum(axis=2) @ np.arange(masks.shape[1], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n[:, None] > 0, np.stack([x, y], axis=1) / n[:, None], np.nan)


def image_tensor(rgb: Tensor) -> Tensor:
    """uint8 ``(3, H, W)`` RGB -> Mask R-CNN's float input in 0-1 (it normalises itself)."""
    return rgb.float() / 255


@dataclass(frozen=True)
class Instances:
    """One image's objects: boxes ``(R, 4)`` x1y1x2y2 px, labels ``(R,)``, masks ``(R, H, W)``
    bool and, for predictions, scores ``(R,)``."""

    boxes: np.ndarray
    labels: np.ndarray
    masks: np.ndarray
    scores: np.ndarray | None = None


def ground_truth_instances(sample: Sample) -> Instances:
    """The objects of a :class:`~oognet.data.dataset.GraspDataset` sample."""
    t = sample["target"]
    return Instances(boxes=t["boxes"].cpu().numpy(), labels=t["labels"].cpu().numpy(),
                     masks=t["masks"].cpu().numpy().astype(bool))


def predicted_instances(output: dict[str, Tensor],
                        mask_threshold: float = MASK_THRESHOLD) -> Instances:
    """Mask R-CNN's output for one image, masks ``(R, 1, H, W)`` thresholded to bool."""
    return Instances(boxes=output["boxes"].detach().cpu().numpy(),
                     labels=output["labels"].cpu().numpy(),
                     masks=(output["masks"][:, 0] > mask_threshold).cpu().numpy(),
                     scores=output["scores"].detach().cpu().numpy())


def _xywh(box: np.ndarray) -> list[float]:
    return [float(box[0]), float(box[1]), float(box[2] - box[0]), float(box[3] - box[1])]


def coco_instance_map(gts: Sequence[Instances], preds: Sequence[Instances]) -> dict[str, float]:
    """Box and mask AP@[.5:.95] and AP@.5 by pycocotools, in [0, 1]: ``box_map``,
    ``box_ap50``, ``mask_map``, ``mask_ap50`` (0 without ground truth or detections)."""
    images, anns = [], []
    results: dict[str, list[dict[str, Any]]] = {"bbox": [], "segm": []}
    for n, (g, p) in enumerate(zip(gts, preds, strict=True)):
        images.append({"id": n, "height": g.masks.shape[1], "width": g.masks.shape[2]})
        for box, label, mask in zip(g.boxes, g.labels, g.masks, strict=True):
            anns.append({"id": len(anns) + 1, "image_id": n, "category_id": int(label),
                         "bbox": _xywh(box), "area": float(mask.sum()), "iscrowd": 0,
                         "segmentation": encode_mask(mask)})
        assert p.scores is not None, "predictions need scores"
        for box, label, score, mask in zip(p.boxes, p.labels, p.scores, p.masks, strict=True):
            base = {"image_id": n, "category_id": int(label), "score": float(score)}
            results["bbox"].append({**base, "bbox": _xywh(box)})
            results["segm"].append({**base, "segmentation": encode_mask(mask)})
    out = {"box_map": 0.0, "box_ap50": 0.0, "mask_map": 0.0, "mask_ap50": 0.0}
    if not anns or not results["bbox"]:
        return out
    cats = sorted({a["category_id"] for a in anns})
    with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
        coco = COCO()
        coco.dataset = {"images": images, "annotations": anns,
                        "categories": [{"id": c} for c in cats]}
        coco.createIndex()
        for iou_type, key in (("bbox", "box"), ("segm", "mask")):
            ev = COCOeval(coco, coco.loadRes(results[iou_type]), iouType=iou_type)
            ev.evaluate()
            ev.accumulate()
            ev.summarize()
            out[f"{key}_map"], out[f"{key}_ap50"] = float(ev.stats[0]), float(ev.stats[1])
    return out


def centroid_error(gts: Sequence[Instances], preds: Sequence[Instances], min_score: float = 0.5,
                   min_iou: float = 0.5) -> tuple[float, float]:
    """How well the centroids the online system would flash (4.3.2) match the objects.

    Per ground-truth object, the highest-scoring detection of its class with score >=
    ``min_score`` and box IoU > ``min_iou`` (and a non-empty mask); returns the mean distance
    (px) between its mask centroid and the true one (eq. 4.3), and the fraction of objects
    that have such a detection. NaN error when none has.
    """
    errors, total = [], 0
    for g, p in zip(gts, preds, strict=True):
        total += len(g.labels)
        assert p.scores is not None, "predictions need scores"
        keep = p.scores >= min_score
        if not len(g.labels) or not keep.any():
            continue
        iou = box_iou(torch.as_tensor(g.boxes, dtype=torch.float32),
                      torch.as_tensor(p.boxes[keep], dtype=torch.float32)).numpy()
        ok = (iou > min_iou) & (g.labels[:, None] == p.labels[keep][None, :])
        true_c, pred_c = object_centroids(g.masks), object_centroids(p.masks[keep])
        scores = p.scores[keep]
        for k in np.flatnonzero(ok.any(axis=1)):
            best = np.flatnonzero(ok[k])[np.argmax(scores[ok[k]])]
            errors.append(float(np.linalg.norm(true_c[k] - pred_c[best])))
    found = [e for e in errors if math.isfinite(e)]  # NaN: the detection's mask is empty
    return (float(np.mean(found)) if found else float("nan"),
            len(found) / total if total else float("nan"))


def split_batch(batch: Sequence[Sample]) -> tuple[list[Tensor], list[dict[str, Tensor]]]:
    """Samples -> Mask R-CNN's images and targets (``boxes``, ``labels``, ``masks``)."""
    return ([image_tensor(s["rgb"]) for s in batch],
            [{k: s["target"][k] for k in ("boxes", "labels", "masks")} for s in batch])


class MaskRCNNModule(L.LightningModule):
    """Mask R-CNN fine-tuning with box and mask mAP on validation and test.

    SGD with ``lr``/``momentum``/``weight_decay``; StepLR multiplies the rate by ``lr_gamma``
    every ``lr_step_iters`` optimiser steps. ``run_config`` goes into the hyper-parameters of
    every Lightning checkpoint. After a validation or test epoch ``evaluation`` holds the
    :func:`coco_instance_map` numbers plus ``centroid_error_px`` and ``centroid_recall``.
    """

    def __init__(self, model: MaskRCNN, lr: float = 2.5e-3, momentum: float = 0.9,
                 weight_decay: float = 1e-4, lr_step_iters: int = 10_000, lr_gamma: float = 0.1,
                 mask_threshold: float = MASK_THRESHOLD,
                 run_config: dict[str, Any] | None = None) -> None:
        super().__init__()
        if lr <= 0 or lr_step_iters < 1:
            raise ValueError(f"need lr > 0 and lr_step_iters >= 1, got {lr}, {lr_step_iters}")
        self.save_hyperparameters(ignore=["model"])
        self.model = model
        self._pairs: list[tuple[Instances, Instances]] = []
        self.evaluation: dict[str, float] | None = None

    def training_step(self, batch: Sequence[Sample], batch_idx: int) -> Tensor:
        images, targets = split_batch(batch)
        losses = self.model(images, targets)
        loss = sum(losses.values())
        n = len(batch)
        self.log_dict({f"train/{k}": v for k, v in losses.items()}, batch_size=n)
        self.log("train/loss", loss, prog_bar=True, batch_size=n)
        self.log("lr", self.optimizers().param_groups[0]["lr"], batch_size=n)
        return loss

    def _collect(self, batch: Sequence[Sample]) -> None:
        images, _ = split_batch(batch)
        outputs = self.model(images)
        self._pairs.extend((ground_truth_instances(s),
                            predicted_instances(o, self.hparams.mask_threshold))
                           for s, o in zip(batch, outputs, strict=True))

    def validation_step(self, batch: Sequence[Sample], batch_idx: int) -> None:
        self._collect(batch)

    def test_step(self, batch: Sequence[Sample], batch_idx: int) -> None:
        self._collect(batch)

    def _evaluate(self, prefix: str) -> None:
        gts, preds = zip(*self._pairs, strict=True) if self._pairs else ((), ())
        self._pairs.clear()
        ev = coco_instance_map(gts, preds)
        ev["centroid_error_px"], ev["centroid_recall"] = centroid_error(gts, preds)
        self.evaluation = ev
        self.log_dict({f"{prefix}_{k}": v for k, v in ev.items()})

    def on_validation_epoch_end(self) -> None:
        self._evaluate("val")

    def on_test_epoch_end(self) -> None:
        self._evaluate("test")

    def configure_optimizers(self) -> dict[str, Any]:
        hp = self.hparams
        optimizer, scheduler = optimizer_and_schedule(  # SGD, no warm-up: a plain step decay
            [p for p in self.model.parameters() if p.requires_grad], "sgd", hp.lr,
            hp.momentum, hp.weight_decay, 0, hp.lr_step_iters, hp.lr_gamma)
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}


def save_maskrcnn(model: MaskRCNN, path: str | os.PathLike[str],
                  run_config: dict[str, Any] | None = None) -> Path:
    """Write ``model`` (built by :func:`maskrcnn`), its config, class names and the resolved
    ``run_config`` to ``path`` atomically."""
    config = getattr(model, "config", None)
    if not isinstance(model, MaskRCNN) or not config:
        raise TypeError("model must be a MaskRCNN built by oognet.maskrcnn.maskrcnn()")
    payload = {"format": CHECKPOINT_FORMAT, "config": config,
               "class_names": config["class_names"], "run_config": run_config,
               "state_dict": model.state_dict()}
    return atomic_write(path, lambda tmp: torch.save(payload, tmp))


def load_maskrcnn(path: str | os.PathLike[str],
                  map_location: str | torch.device = "cpu") -> MaskRCNN:
    """The model saved by :func:`save_maskrcnn`, in eval mode (no weights file needed)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    payload = load_torch_file(path, map_location)
    fmt = payload.get("format") if isinstance(payload, dict) else None
    if fmt != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not a Mask R-CNN checkpoint (format {fmt!r}, expected "
                         f"{CHECKPOINT_FORMAT!r})")
    model = maskrcnn(**payload["config"], pretrained=False)
    model.load_state_dict(payload["state_dict"])
    return model.eval()


@dataclass(frozen=True)
class DetectedObject:
    """One object as 4.3.2 needs it, in the pixels of the input image: ``box`` x1, y1, x2, y2;
    ``mask`` ``(H, W)`` bool; ``centroid`` (x, y) of the mask (eq. 4.3, NaN if empty)."""

    class_name: str
    label: int
    score: float
    box: tuple[float, float, float, float]
    mask: np.ndarray
    centroid: tuple[float, float]


class ObjectDetector:
    """Mask R-CNN behind one call: ``detector(rgb) -> list[DetectedObject]``, best first;
    ``rgb`` ``(H, W, 3)`` uint8. Detections scoring below ``min_score`` are dropped."""

    def __init__(self, model: MaskRCNN, device: str | torch.device = "cpu",
                 min_score: float = 0.0, mask_threshold: float = MASK_THRESHOLD) -> None:
        names = model.config.get("class_names")
        if not names:
            raise ValueError("the model has no class names; build it with class_names=[...]")
        self.class_names: list[str] = list(names)
        self.device = torch.device(device)
        self.model = model.eval().to(self.device)
        self.min_score, self.mask_threshold = min_score, mask_threshold

    def __call__(self, rgb: np.ndarray) -> list[DetectedObject]:
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
                or rgb.shape[2] != 3:
            raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got "
                             f"{getattr(rgb, 'shape', None)} {getattr(rgb, 'dtype', type(rgb))}")
        image = image_tensor(torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))))
        with torch.no_grad():
            out = self.model([image.to(self.device)])[0]
        found = predicted_instances(out, self.mask_threshold)
        assert found.scores is not None
        centroids = object_centroids(found.masks)
        return [DetectedObject(class_name=self.class_names[int(lab) - 1], label=int(lab),
                               score=float(s), box=tuple(float(v) for v in b), mask=m,
                               centroid=(float(c[0]), float(c[1])))
                for b, lab, s, m, c in zip(found.boxes, found.labels, found.scores, found.masks,
                                           centroids, strict=True)
                if s >= self.min_score]


def load_object_detector(path: str | os.PathLike[str], device: str | torch.device = "cpu",
                         min_score: float = 0.0) -> ObjectDetector:
    """An :class:`ObjectDetector` from a checkpoint written by :func:`save_maskrcnn`."""
    return ObjectDetector(load_maskrcnn(path), device, min_score)


def build_model(cfg_model: DictConfig, class_names: list[str]) -> MaskRCNN:
    """Mask R-CNN from a ``configs/model/maskrcnn*.yaml`` group. ``pretrained: true`` needs
    ``weights_path`` to exist (the error names ``model.weights_path`` and the opt-out)."""
    weights_path = None
    if cfg_model.pretrained:
        weights_path = Path(str(cfg_model.weights_path))
        if not weights_path.is_file():
            name = WEIGHT_FILES.get((cfg_model.backbone, cfg_model.weights), "the weights file")
            raise FileNotFoundError(
                f"model.weights_path={weights_path} does not exist. Save torchvision's "
                f"{cfg_model.weights} state dict ({name}) there on a machine with internet "
                f"access, or pass model.pretrained=false to train from random weights "
                f"explicitly.")
    return maskrcnn(len(class_names), backbone=cfg_model.backbone,
                    pretrained=bool(cfg_model.pretrained), weights=cfg_model.weights,
                    weights_path=weights_path, norm=cfg_model.norm,
                    trainable_layers=cfg_model.trainable_layers, min_size=cfg_model.min_size,
                    max_size=cfg_model.max_size, detections_per_img=cfg_model.detections_per_img,
                    class_names=class_names)


def detection_latency_ms(model: MaskRCNN, images: Sequence[Tensor], device: torch.device,
                         ) -> float:
    """Median time (ms) of one single-image forward pass (eval), after one warm-up call."""
    model.eval()
    times = []
    with torch.no_grad():
        for k, image in enumerate(images):
            image = image.to(device)
            start = time.perf_counter()
            model([image])
            if device.type == "cuda":
                torch.cuda.synchronize(device)
            if k:  # the first call warms up
                times.append(1000 * (time.perf_counter() - start))
    return statistics.median(times) if times else float("nan")


@dataclass
class MaskRCNNResult:
    """What a ``task: maskrcnn`` run measured: the ``metrics.csv`` row and the table."""

    row: dict[str, Any]
    table: str


def _pct(x: float) -> float:
    return round(100 * x, 2) if math.isfinite(x) else float("nan")


def results_table(row: dict[str, Any], reference: DictConfig | None) -> str:
    """Markdown table of the test numbers, with the thesis' time (4.7.4) beside them."""
    lines = ["| Model | box mAP (%) | box AP50 (%) | mask mAP (%) | mask AP50 (%) "
             "| centroid error (px) | centroid recall (%) | detection (ms) |",
             "|---|---|---|---|---|---|---|---|",
             f"| {row['experiment']} (seed {row['seed']}, {row['n_test']} test images) "
             f"| {row['test_box_map']:.1f} | {row['test_box_ap50']:.1f} "
             f"| {row['test_mask_map']:.1f} | {row['test_mask_ap50']:.1f} "
             f"| {row['test_centroid_error_px']:.1f} | {row['test_centroid_recall']:.1f} "
             f"| {row['detection_ms']:.0f} |"]
    if reference is not None:
        lines.append(f"| Thesis: {reference.source} | – | – | – | – | – | – "
                     f"| {1000 * reference.detection_s:.0f} |")
    return "\n".join(lines) + "\n"


def _logger(cfg_logger: DictConfig | None) -> Any:
    """The configured logger (``False``: none)."""
    if cfg_logger is None or not cfg_logger.get("_target_"):
        return False
    return instantiate(cfg_logger, name="maskrcnn")


def run_maskrcnn_experiment(cfg: DictConfig, output_dir: Path) -> MaskRCNNResult:
    """Fine-tune Mask R-CNN, keep the best epoch by validation mask mAP, test on the held-out
    20 % and write ``config_resolved.yaml``, ``metrics.csv``, ``results.md``,
    ``checkpoints/best.ckpt`` (Lightning, atomic) and ``maskrcnn.pt`` (:func:`save_maskrcnn`)."""
    output_dir = Path(output_dir)
    run_config = OmegaConf.to_container(cfg_job(cfg), resolve=True)
    atomic_write_text(output_dir / "config_resolved.yaml",
                      OmegaConf.to_yaml(cfg_job(cfg), resolve=True))
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    data: GraspTrainingData = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    model = build_model(cfg.model, data.class_names())
    assert data.train_set is not None and data.val_set is not None and data.test_set is not None
    opt = cfg.model.optimizer
    module = MaskRCNNModule(model, lr=opt.lr, momentum=opt.momentum,
                            weight_decay=opt.weight_decay, lr_step_iters=opt.lr_step_iters,
                            lr_gamma=opt.lr_gamma, mask_threshold=cfg.model.mask_threshold,
                            run_config=run_config)
    ckpt = ModelCheckpoint(dirpath=output_dir / "checkpoints", filename="best",
                           monitor="val_mask_map", mode="max", save_top_k=1,
                           enable_version_counter=False)
    trainer = instantiate(cfg.trainer, max_epochs=int(cfg.model.epochs),
                          logger=_logger(cfg.get("logger")), callbacks=[ckpt],
                          plugins=[AtomicCheckpointIO()], default_root_dir=str(output_dir))
    start = time.perf_counter()
    trainer.fit(module, datamodule=data)
    train_s = time.perf_counter() - start
    best = ckpt.best_model_path  # empty under fast_dev_run
    if best:
        # Our own checkpoint file (it holds the run config, not only tensors).
        module.load_state_dict(torch.load(best, map_location="cpu", weights_only=False)
                               ["state_dict"])
    best_val = float(ckpt.best_model_score) if best else float("nan")
    trainer.test(module, datamodule=data, verbose=False)
    ev = module.evaluation
    assert ev is not None
    device = next(model.parameters()).device
    n_timed = min(len(data.test_set), 11)
    latency = detection_latency_ms(model, [image_tensor(data.test_set[i]["rgb"])
                                           for i in range(n_timed)], device)
    export = save_maskrcnn(model.cpu().eval(), output_dir / "maskrcnn.pt", run_config)
    row = {"experiment": cfg.experiment_name, "seed": int(cfg.seed),
           "n_train": len(data.train_set), "n_val": len(data.val_set),
           "n_test": len(data.test_set), "epochs": int(cfg.model.epochs),
           "best_val_mask_map": _pct(best_val),
           **{f"test_{k}": _pct(ev[k]) for k in ("box_map", "box_ap50", "mask_map",
                                                 "mask_ap50", "centroid_recall")},
           "test_centroid_error_px": round(ev["centroid_error_px"], 2),
           "detection_ms": round(latency, 1), "device": str(device),
           "train_s": round(train_s, 1), "checkpoint": best, "export": str(export)}
    table = results_table(row, cfg.get("reference"))
    write_csv(output_dir / "metrics.csv", [row])
    atomic_write_text(output_dir / "results.md", table)
    return MaskRCNNResult(row=row, table=table)


__all__ = ["DetectedObject", "Instances", "MaskRCNNModule", "MaskRCNNResult", "ObjectDetector",
           "build_model", "centroid_error", "coco_instance_map", "load_maskrcnn",
           "load_object_detector", "maskrcnn", "object_centroids", "run_maskrcnn_experiment",
           "save_maskrcnn"]
