"""Fine-tuning of Mask R-CNN (thesis 4.3.2), the runner of ``experiment=maskrcnn*``.

The thesis does not say how its Mask R-CNN was trained. Here it is fine-tuned on the dataset's
instance masks (4.6.1) with torchvision's reference recipe (SGD, momentum 0.9, weight decay
1e-4), the best epoch chosen by validation mask mAP, and tested on the 20 % test split of 4.6.3
with pycocotools (box and mask AP) and the centroid error (:mod:`oognet.detection.metrics`).

Outputs of :func:`run_maskrcnn_experiment`, besides those of
:func:`oognet.training.runner.run_detector`: ``maskrcnn.pt``
(:func:`oognet.detection.save_maskrcnn`, loaded by :func:`oognet.detection.load_object_detector`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torch import Tensor
from torchvision.models.detection import MaskRCNN

from bcirun.timing import time_calls
from oognet.data.datamodule import GraspTrainingData
from oognet.detection.checkpoint import load_maskrcnn, save_maskrcnn
from oognet.detection.instances import (
    MASK_THRESHOLD,
    Instances,
    ground_truth_instances,
    image_tensor,
    predicted_instances,
)
from oognet.detection.metrics import centroid_error, coco_instance_map
from oognet.detection.model import WEIGHT_FILES, maskrcnn
from oognet.training.module import Batch, DetectorModule
from oognet.training.runner import (
    DetectorResult,
    DetectorTask,
    Stage,
    percent,
    pretrained_weights_path,
    run_detector,
)

# the factory arguments that shape the weights: a checkpoint of model.init_from must agree
WEIGHT_SHAPING = ("num_classes", "backbone", "norm", "fpn_channels", "anchor_sizes",
                  "box_head_size", "mask_head_channels")
TIMED_IMAGES = 11  # test images of the detection time: one warm-up call, then one call each


def split_batch(batch: Batch) -> tuple[list[Tensor], list[dict[str, Tensor]]]:
    """Samples -> Mask R-CNN's images and targets (``boxes``, ``labels``, ``masks``)."""
    return ([image_tensor(s["rgb"]) for s in batch],
            [{k: s["target"][k] for k in ("boxes", "labels", "masks")} for s in batch])


class MaskRCNNModule(DetectorModule):
    """Mask R-CNN fine-tuning with box and mask mAP on validation and test.

    ``optimizer``: see :class:`~oognet.training.module.DetectorModule` (torchvision's recipe:
    SGD with a step decay). ``mask_threshold``: mask probability above which a pixel is the
    object. ``evaluation`` holds the :func:`coco_instance_map` numbers plus
    ``centroid_error_px`` (median) and ``centroid_recall`` (:func:`centroid_error`).
    """

    def __init__(self, model: MaskRCNN, optimizer: dict[str, Any],
                 mask_threshold: float = MASK_THRESHOLD,
                 run_config: dict[str, Any] | None = None) -> None:
        super().__init__(model, optimizer, run_config)

    def losses(self, batch: Batch) -> dict[str, Tensor]:
        images, targets = split_batch(batch)
        return self.model(images, targets)

    def pairs(self, batch: Batch) -> list[tuple[Instances, Instances]]:
        images, _ = split_batch(batch)
        outputs = self.model(images)
        return [(ground_truth_instances(s), predicted_instances(o, self.hparams.mask_threshold))
                for s, o in zip(batch, outputs, strict=True)]

    def scores(self, pairs: Sequence[tuple[Instances, Instances]],
               ) -> tuple[dict[str, float], dict[str, float]]:
        gts, preds = zip(*pairs, strict=True) if pairs else ((), ())
        ev = coco_instance_map(gts, preds)
        ev["centroid_error_px"], ev["centroid_recall"] = centroid_error(gts, preds)
        return ev, ev


def build_model(cfg_model: DictConfig, class_names: list[str]) -> MaskRCNN:
    """Mask R-CNN from a ``configs/model/maskrcnn.yaml`` group.

    Parameters
    ----------
    cfg_model : DictConfig
        The ``model`` node: the arguments of :func:`oognet.detection.model.maskrcnn`
        (``pretrained: true`` needs ``weights_path`` to exist; the error names
        ``model.weights_path`` and the opt-out).
    class_names : list of str
        The dataset's category names, in label order 1..K.

    Returns
    -------
    MaskRCNN
        Random or pretrained weights, or, with ``model.init_from`` (a ``maskrcnn.pt`` of
        this project, e.g. to fine-tune on new frames), that file's weights: its class
        names and its parts' sizes must be the config's (``ValueError`` naming the field
        otherwise), and ``model.pretrained`` must be false.
    """
    init_from = cfg_model.get("init_from")
    if init_from and cfg_model.pretrained:
        raise ValueError(f"model.init_from={init_from} and model.pretrained=true both give the "
                         f"starting weights; pass model.pretrained=false with model.init_from")
    name = WEIGHT_FILES.get((cfg_model.backbone, cfg_model.weights), "the weights file")
    weights_path = pretrained_weights_path(cfg_model, (
        f"Save torchvision's {cfg_model.weights} state dict ({name}) there on a machine with "
        f"internet access"))
    model = maskrcnn(len(class_names), backbone=cfg_model.backbone,
                    pretrained=bool(cfg_model.pretrained), weights=cfg_model.weights,
                    weights_path=weights_path, norm=cfg_model.norm,
                    trainable_layers=cfg_model.trainable_layers, min_size=cfg_model.min_size,
                    max_size=cfg_model.max_size, detections_per_img=cfg_model.detections_per_img,
                    class_names=class_names, fpn_channels=cfg_model.fpn_channels,
                    anchor_sizes=list(cfg_model.anchor_sizes),
                    box_head_size=cfg_model.box_head_size,
                    mask_head_channels=cfg_model.mask_head_channels,
                    rpn_proposals_train=cfg_model.rpn_proposals_train,
                    rpn_proposals_test=cfg_model.rpn_proposals_test,
                    roi_samples=cfg_model.roi_samples)
    if init_from:
        load_starting_weights(model, Path(str(init_from)), class_names)
    return model


def load_starting_weights(model: MaskRCNN, path: Path, class_names: list[str]) -> None:
    """Copy the weights of the :func:`~oognet.detection.save_maskrcnn` file ``path`` into
    ``model`` (``model.init_from``); errors name the field and what differs."""
    if not path.is_file():
        raise FileNotFoundError(f"model.init_from={path} does not exist: give a maskrcnn.pt "
                                f"written by train.py experiment=maskrcnn* (e.g. "
                                f"outputs/maskrcnn_cpu/run/maskrcnn.pt)")
    saved = load_maskrcnn(path)
    if list(saved.config["class_names"]) != list(class_names):
        raise ValueError(f"model.init_from={path} was trained on the classes "
                         f"{saved.config['class_names']}, the dataset has {class_names}")
    differ = {k: (saved.config.get(k), model.config.get(k)) for k in WEIGHT_SHAPING
              if saved.config.get(k) != model.config.get(k)}
    if differ:
        what = ", ".join(f"model.{k} (file {a}, config {b})" for k, (a, b) in differ.items())
        raise ValueError(f"model.init_from={path} differs from the config in {what}")
    model.load_state_dict(saved.state_dict())


def results_table(row: dict[str, Any], reference: DictConfig | None) -> str:
    """Markdown table of the test numbers, with the thesis' time (4.7.4) beside them and,
    for a run that started from a trained model, that model's numbers on the same images."""
    def scores(prefix: str) -> str:
        return (f"| {row[prefix + 'box_map']:.1f} | {row[prefix + 'box_ap50']:.1f} "
                f"| {row[prefix + 'mask_map']:.1f} | {row[prefix + 'mask_ap50']:.1f} "
                f"| {row[prefix + 'centroid_error_px']:.1f} "
                f"| {row[prefix + 'centroid_recall']:.1f} ")

    lines = ["| Model | box mAP (%) | box AP50 (%) | mask mAP (%) | mask AP50 (%) "
             "| median centroid error (px) | centroid recall (%) | detection (ms) |",
             "|---|---|---|---|---|---|---|---|"]
    if "start_box_map" in row:
        lines.append(f"| the starting model (model.init_from), same test images "
                     f"{scores('start_')}| – |")
    lines.append(f"| {row['experiment']} (seed {row['seed']}, {row['n_test']} test images) "
                 f"{scores('test_')}| {row['detection_ms']:.0f} |")
    if reference is not None:
        lines.append(f"| Thesis: {reference.source} | – | – | – | – | – | – "
                     f"| {1000 * reference.detection_s:.0f} |")
    return "\n".join(lines) + "\n"


class MaskRCNNTask(DetectorTask):
    """Mask R-CNN's part of a run: one stage, the best epoch by validation mask mAP, the
    single-image detection time and the model file."""

    objective = "test_mask_map"

    def build_model(self, cfg: DictConfig, data: GraspTrainingData) -> MaskRCNN:
        return build_model(cfg.model, data.class_names())

    def stages(self, cfg: DictConfig) -> list[Stage]:
        return [Stage("maskrcnn", int(cfg.model.epochs), monitor="val_mask_map")]

    def starts_trained(self, cfg: DictConfig) -> bool:
        return bool(cfg.model.get("init_from"))

    def module(self, cfg: DictConfig, model: MaskRCNN, stage: Stage,
               run_config: dict[str, Any]) -> MaskRCNNModule:
        return MaskRCNNModule(model, OmegaConf.to_container(cfg.model.optimizer, resolve=True),
                              mask_threshold=cfg.model.mask_threshold, run_config=run_config)

    def scores(self, cfg: DictConfig, evaluation: dict[str, float],
               best_val: float) -> dict[str, Any]:
        ev = evaluation
        return {"epochs": int(cfg.model.epochs), "best_val_mask_map": percent(best_val),
                **{f"test_{k}": percent(ev[k]) for k in ("box_map", "box_ap50", "mask_map",
                                                         "mask_ap50", "centroid_recall")},
                "test_centroid_error_px": round(ev["centroid_error_px"], 2)}

    def measure(self, cfg: DictConfig, model: MaskRCNN,
                data: GraspTrainingData) -> dict[str, Any]:
        """The median time (ms) of one single-image forward pass on the device it trained on
        (:func:`bcirun.timing.time_calls`), on up to :data:`TIMED_IMAGES` test images."""
        assert data.test_set is not None
        device = next(model.parameters()).device
        images = [image_tensor(data.test_set[i]["rgb"]).to(device)
                  for i in range(min(len(data.test_set), TIMED_IMAGES))]
        model.eval()
        with torch.no_grad():
            timing = time_calls(lambda image: model([image]), images, device=device)
        return {"detection_ms": round(timing.median_ms, 1), "device": str(device)}

    def save(self, model: MaskRCNN, output_dir: Path,
             run_config: dict[str, Any]) -> dict[str, str]:
        return {"export": str(save_maskrcnn(model.cpu().eval(), output_dir / "maskrcnn.pt",
                                            run_config))}

    def table(self, row: dict[str, Any], reference: DictConfig | None) -> str:
        return results_table(row, reference)


def run_maskrcnn_experiment(cfg: DictConfig, output_dir: Path) -> DetectorResult:
    """Fine-tune Mask R-CNN, keep the best epoch by validation mask mAP, test on the held-out
    20 % and write the outputs of the module docstring.

    Parameters
    ----------
    cfg : DictConfig
        A composed ``experiment=maskrcnn*`` run config.
    output_dir : Path
        The run folder.

    Returns
    -------
    DetectorResult
        The ``metrics.csv`` row, the table, the test scores and the objective (test mask
        mAP, %).
    """
    return run_detector(cfg, output_dir, MaskRCNNTask())
