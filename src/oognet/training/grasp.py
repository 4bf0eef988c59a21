"""Training of OOGNet (thesis 4.6.2-4.6.3), the runner of ``experiment=oognet*``.

Shapes: ``N`` images of a batch, ``R`` objects of an image, ``G`` grasps of an image.

4.6.3: the RPN is trained first, then the whole network end to end; SGD with momentum 0.9,
initial learning rate 1e-4, divided by 10 every 10,000 iterations. Stage ``"rpn"`` runs the two
backbone streams and the RPN only (the ROI heads are frozen and not run, so their losses never
enter); stage ``"end_to_end"`` trains everything on the sum of all five losses (RPN + eq. 4.8).
Each stage has its own optimiser and schedule, as in Faster R-CNN's staged training [111].

Model selection: the best end-to-end epoch by mAPg (4.7.3) on the validation part of
:class:`~oognet.data.datamodule.GraspTrainingData`; the 20 % test split of 4.6.3 is only used
once, for the final numbers.

Outputs of :func:`run_grasp_experiment` in the run folder, besides those of
:func:`oognet.training.runner.run_detector` (``config_resolved.yaml``, ``metrics.csv`` with %
values, ``results.md`` beside the thesis' Table 4.4 value, ``checkpoints/``):
``training_curves.png`` (with the CSV logger, :mod:`oognet.curves`), ``oognet.pt``
(:func:`oognet.model.save_oognet`, with the run config) and ``oognet.torchscript.pt``
(:func:`oognet.model.export_oognet`); both load with :func:`oognet.model.load_grasp_detector`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from torch import Tensor

from oognet.curves import STAGES, latest_stage_log, plot_training_curves
from oognet.data.datamodule import GraspTrainingData, training_targets
from oognet.data.dataset import GraspDataset, Sample
from oognet.metrics.mapg import GraspEvaluation, GroundTruth, Predictions, evaluate
from oognet.model import OOGNet, export_oognet, fit_target_stats, oognet, save_oognet
from oognet.model.rpn import fit_anchor_sizes
from oognet.training.module import Batch, DetectorModule
from oognet.training.runner import (
    DetectorResult,
    DetectorTask,
    Stage,
    percent,
    pretrained_weights_path,
    run_detector,
)

log = logging.getLogger(__name__)


def split_batch(batch: Batch) -> tuple[list[Tensor], list[Tensor], list[dict[str, Tensor]]]:
    """Samples of :class:`GraspDataset` -> OOGNet's RGB list, depth list and targets."""
    return ([s["rgb"] for s in batch], [s["depth3"] for s in batch],
            [s["target"] for s in batch])


def ground_truth_of(sample: Sample) -> GroundTruth:
    """The evaluator's ground truth of one sample: boxes, labels and each object's grasps."""
    t = {k: v.detach().cpu().numpy() for k, v in sample["target"].items()}
    grasps = [t["grasps"][t["grasp_object"] == k] for k in range(len(t["labels"]))]
    return GroundTruth(boxes=t["boxes"], labels=t["labels"], grasps=grasps,
                       image_size=tuple(sample["rgb"].shape[1:]))


def predictions_of(detection: dict[str, Tensor]) -> Predictions:
    """The evaluator's predictions from one image's OOGNet output."""
    d = {k: v.detach().cpu().numpy() for k, v in detection.items()}
    return Predictions(boxes=d["boxes"], labels=d["labels"], scores=d["scores"],
                       grasps=d["grasps"])


def rpn_losses(model: OOGNet, rgb: list[Tensor], depth: list[Tensor],
               targets: list[dict[str, Tensor]]) -> dict[str, Tensor]:
    """Stage 1 of 4.6.3: the Faster R-CNN RPN losses through the two streams, no ROI heads."""
    images = model._merge_inputs(rgb, depth)
    batch, targets = model.transform(
        images, [{"boxes": t["boxes"].float(), "labels": t["labels"]} for t in targets])
    _, losses = model.rpn(batch, model.backbone(batch.tensors), targets)
    return losses


class OOGNetModule(DetectorModule):
    """One training stage of OOGNet (4.6.3) with mAPg (4.7.3) on validation and test.

    ``stage``: ``"rpn"`` (streams + RPN; ROI heads frozen and skipped) or ``"end_to_end"``;
    the training losses are logged under the stage's name. ``optimizer``: see
    :class:`~oognet.training.module.DetectorModule` (4.6.3: SGD; ``adamw`` for the CPU
    profile's random start). ``evaluation`` is a :class:`GraspEvaluation`.
    """

    def __init__(self, model: OOGNet, stage: str, optimizer: dict[str, Any],
                 run_config: dict[str, Any] | None = None) -> None:
        if stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
        super().__init__(model, optimizer, run_config)
        self.stage = self.loss_prefix = stage
        for p in model.roi_heads.parameters():
            p.requires_grad_(stage == "end_to_end")

    def losses(self, batch: Batch) -> dict[str, Tensor]:
        rgb, depth, targets = split_batch(batch)
        return (rpn_losses(self.model, rgb, depth, targets) if self.stage == "rpn"
                else self.model(rgb, depth, targets))

    def pairs(self, batch: Batch) -> list[tuple[GroundTruth, Predictions]]:
        rgb, depth, _ = split_batch(batch)
        detections = self.model(rgb, depth)
        return [(ground_truth_of(s), predictions_of(d))
                for s, d in zip(batch, detections, strict=True)]

    def scores(self, pairs: Sequence[tuple[GroundTruth, Predictions]],
               ) -> tuple[GraspEvaluation, dict[str, float]]:
        gts, preds = zip(*pairs, strict=True) if pairs else ((), ())
        ev = evaluate(gts, preds)
        return ev, {"mapg": ev.mapg, "detection_map": ev.detection_map,
                    "top1_grasp_success": ev.top1_grasp_success}


def resolve_anchor_sizes(cfg_model: DictConfig, train_set: GraspDataset | None,
                         ) -> tuple[float, float, float]:
    """The RPN's 3 anchor scales (px of the network input; 4.4.1 gives their number, not their
    sizes) from ``model.anchor_sizes``: ``profile`` (``model.profile.anchor_sizes``, the
    profile's scaled Faster R-CNN sizes), ``fit`` (quantiles of ``train_set``'s object sizes,
    :func:`oognet.model.rpn.fit_anchor_sizes`) or a list of 3 sizes."""
    value = cfg_model.anchor_sizes
    profile = cfg_model.profile
    if value == "profile":
        sizes = list(profile.anchor_sizes)
    elif value == "fit":
        if train_set is None:
            raise ValueError("model.anchor_sizes=fit needs the training set to fit the anchors to")
        boxes = [torch.as_tensor(t["boxes"]) for t in training_targets(train_set)]
        shapes = [(int(train_set.image_info(i)["height"]), int(train_set.image_info(i)["width"]))
                  for i in range(len(train_set))]
        return fit_anchor_sizes(boxes, shapes, int(profile.min_size), int(profile.max_size))
    else:
        sizes = list(value) if OmegaConf.is_list(value) else []
    if len(sizes) != 3 or not all(isinstance(v, int | float) and v > 0 for v in sizes):
        raise ValueError(f"model.anchor_sizes must be 'profile', 'fit' or 3 positive sizes in "
                         f"px, got {value!r}")
    return float(sizes[0]), float(sizes[1]), float(sizes[2])


def build_model(cfg_model: DictConfig, class_names: list[str],
                train_set: GraspDataset | None = None) -> OOGNet:
    """OOGNet from a ``configs/model/oognet.yaml`` group (4.4, 4.6.2).

    Parameters
    ----------
    cfg_model : DictConfig
        The ``model`` node: ``backbone`` and ``profile`` (the network's sizes,
        ``configs/model/oognet_profile``), ``anchor_sizes`` (:func:`resolve_anchor_sizes`),
        ``pretrained`` / ``weights_path`` (``pretrained: true`` needs the file: torchvision's
        ImageNet state dict; ``false`` is the explicit random start and ignores the path),
        the heads (``angle_encoding``, ``angle_bins``, ``box_head``, ``grasp_output``) and
        ``loss`` (λ, λ' of eq. 4.8 and the grasp target).
    class_names : list of str
        The dataset's category names, in label order 1..K.
    train_set : GraspDataset, optional
        What ``model.anchor_sizes=fit`` fits the anchors to.

    Returns
    -------
    OOGNet
        In training mode, without target statistics (:func:`fit_target_stats`).
    """
    weights_path = pretrained_weights_path(cfg_model, (
        f"Save torchvision's ImageNet {cfg_model.backbone} state dict there (torch.save("
        f"torchvision.models.{cfg_model.backbone}(weights='IMAGENET1K_V1').state_dict(), path) "
        f"on a machine with internet access)"))
    profile = {k: v for k, v in OmegaConf.to_container(cfg_model.profile, resolve=True).items()
               if k != "anchor_sizes"}
    return oognet(len(class_names), backbone=cfg_model.backbone, weights_path=weights_path,
                  pretrained=bool(cfg_model.pretrained), angle_encoding=cfg_model.angle_encoding,
                  class_names=class_names, anchor_sizes=resolve_anchor_sizes(cfg_model, train_set),
                  box_weight=float(cfg_model.loss.box_weight),  # λ, λ' of eq. 4.8
                  grasp_weight=float(cfg_model.loss.grasp_weight), box_head=cfg_model.box_head,
                  grasp_target=cfg_model.loss.grasp_target, grasp_output=cfg_model.grasp_output,
                  angle_bins=int(cfg_model.angle_bins), **profile)


def results_table(row: dict[str, Any], reference: DictConfig | None) -> str:
    """Markdown table of the test numbers, with the thesis' Table 4.4 value beside them."""
    lines = ["| Model | mAPg (%) | detection mAP (%) | detection AP50 (%) | top-1 grasp (%) |",
             "|---|---|---|---|---|",
             f"| {row['experiment']} (seed {row['seed']}, {row['n_test']} test images) "
             f"| {row['test_mapg']:.1f} | {row['test_detection_map']:.1f} "
             f"| {row['test_detection_ap50']:.1f} | {row['test_top1_grasp_success']:.1f} |"]
    if reference is not None:
        lines.append(f"| Thesis: {reference.source} | {reference.mapg:.1f} | – | – | – |")
    return "\n".join(lines) + "\n"


class OOGNetTask(DetectorTask):
    """OOGNet's part of a run: the two stages of 4.6.3, the best end-to-end epoch by
    validation mAPg, the checkpoint and the TorchScript program."""

    objective = "test_mapg"

    def build_model(self, cfg: DictConfig, data: GraspTrainingData) -> OOGNet:
        model = build_model(cfg.model, data.class_names(), data.train_set)
        log.info("OOGNet anchor sizes (px of the %s px input): %s", model.config["min_size"],
                 model.config["anchor_sizes"])
        # 4.4.3: regression targets normalised with statistics of the training set.
        model.set_target_stats(fit_target_stats(training_targets(data.train_set),
                                                model.roi_heads.grasp_coder, seed=cfg.seed))
        return model

    def stages(self, cfg: DictConfig) -> list[Stage]:
        return [Stage("rpn", int(cfg.model.epochs.rpn)),
                Stage("end_to_end", int(cfg.model.epochs.end_to_end), monitor="val_mapg")]

    def module(self, cfg: DictConfig, model: OOGNet, stage: Stage,
               run_config: dict[str, Any]) -> OOGNetModule:
        return OOGNetModule(model, stage.name,
                            OmegaConf.to_container(cfg.model.optimizer, resolve=True),
                            run_config=run_config)

    def scores(self, cfg: DictConfig, evaluation: GraspEvaluation,
               best_val: float) -> dict[str, Any]:
        ev = evaluation
        return {"rpn_epochs": int(cfg.model.epochs.rpn),
                "end_to_end_epochs": int(cfg.model.epochs.end_to_end),
                "best_val_mapg": percent(best_val), "test_mapg": percent(ev.mapg),
                "test_detection_map": percent(ev.detection_map),
                "test_detection_ap50": percent(ev.detection_ap50),
                "test_top1_grasp_success": percent(ev.top1_grasp_success)}

    def save(self, model: OOGNet, output_dir: Path,
             run_config: dict[str, Any]) -> dict[str, str]:
        export = save_oognet(model.cpu().eval(), output_dir / "oognet.pt", run_config=run_config)
        program = export_oognet(model, output_dir / "oognet.torchscript.pt",
                                run_config=run_config)
        return {"export": str(export), "program": str(program)}

    def table(self, row: dict[str, Any], reference: DictConfig | None) -> str:
        return results_table(row, reference)

    def finish(self, output_dir: Path) -> None:
        if latest_stage_log(output_dir / "logs", "end_to_end") is not None:
            plot_training_curves(output_dir / "logs", output_dir / "training_curves.png")


def run_grasp_experiment(cfg: DictConfig, output_dir: Path) -> DetectorResult:
    """Train OOGNet in the two stages of 4.6.3, pick the best epoch by validation mAPg, test on
    the held-out 20 % and write the outputs listed in the module docstring.

    Parameters
    ----------
    cfg : DictConfig
        A composed ``experiment=oognet*`` run config.
    output_dir : Path
        The run folder.

    Returns
    -------
    DetectorResult
        The ``metrics.csv`` row, the Markdown table, the test :class:`GraspEvaluation` and
        the objective (test mAPg, %).
    """
    return run_detector(cfg, output_dir, OOGNetTask())
