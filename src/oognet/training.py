"""Training of OOGNet (thesis 4.6.2-4.6.3) with Lightning, and the runner of ``task: grasp``.

Shapes: ``N`` images of a batch, ``R`` objects of an image, ``G`` grasps of an image.

4.6.3: the RPN is trained first, then the whole network end to end; SGD with momentum 0.9,
initial learning rate 1e-4, divided by 10 every 10,000 iterations. Stage ``"rpn"`` runs the two
backbone streams and the RPN only (the ROI heads are frozen and not run, so their losses never
enter); stage ``"end_to_end"`` trains everything on the sum of all five losses (RPN + eq. 4.8).
Each stage has its own optimiser and schedule, as in Faster R-CNN's staged training [111].

Model selection: the best end-to-end epoch by mAPg (4.7.3) on a validation part carved out of
the training split (``data.val_fraction``); the 20 % test split of 4.6.3 is only used once, for
the final numbers. The thesis names no validation set; this keeps the test images unseen.

Outputs of :func:`run_grasp_experiment` in the run folder: ``config_resolved.yaml``,
``metrics.csv`` (one row, % values), ``results.md`` (beside the thesis' Table 4.4 value),
``training_curves.png`` (with the CSV logger, :mod:`oognet.curves`),
``checkpoints/`` (Lightning, atomic), ``oognet.pt`` (:func:`oognet.model.save_oognet`, with the
run config) and ``oognet.torchscript.pt`` (:func:`oognet.model.export_oognet`); both load with
:func:`oognet.model.load_grasp_detector`.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO
from omegaconf import DictConfig, OmegaConf
from torch import Tensor

from oognet.curves import STAGES, latest_stage_log, plot_training_curves
from oognet.data.augment import AugmentConfig
from oognet.data.datamodule import GraspDataModule, split_image_ids
from oognet.data.dataset import GraspDataset, Sample
from oognet.metrics.mapg import GraspEvaluation, GroundTruth, Predictions, evaluate
from oognet.model import OOGNet, export_oognet, fit_target_stats, oognet, save_oognet
from oognet.model.model import PROFILE_DEFAULTS
from oognet.model.rpn import fit_anchor_sizes

OPTIMIZERS = ("sgd", "adamw")
Batch = Sequence[Sample]
log = logging.getLogger(__name__)


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` for a temporary file beside ``path``, then rename it over ``path``.

    oognet's own copy of :func:`eegnets.io.atomic_write` (oognet does not import eegnets).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning checkpoint writer that saves to a temporary file and renames it."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path: str | os.PathLike[str],
                        storage_options: Any | None = None) -> None:
        atomic_write(path, lambda p: super(AtomicCheckpointIO, self).save_checkpoint(
            checkpoint, p, storage_options))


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


def optimizer_and_schedule(params: list[Tensor], name: str, lr: float, momentum: float,
                           weight_decay: float, warmup_iters: int, lr_step_iters: int | None,
                           lr_gamma: float,
                           ) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LambdaLR]:
    """SGD with ``momentum`` (4.6.3) or AdamW, and its per-step schedule: a linear warm-up
    over ``warmup_iters`` steps, then the rate times ``lr_gamma`` every ``lr_step_iters``
    steps (4.6.3: "we divide the learning rate by 10 every 10000 iterations"; ``None``:
    never). Shared by OOGNet and the Table 4.4 detector, so both train with one recipe."""
    if name not in OPTIMIZERS:
        raise ValueError(f"model.optimizer.name must be one of {OPTIMIZERS}, got {name!r}")
    optimizer = (torch.optim.SGD(params, lr=lr, momentum=momentum, weight_decay=weight_decay)
                 if name == "sgd" else torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay))
    step = lr_step_iters or math.inf
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda i: min(1.0, (i + 1) / (warmup_iters + 1)) * lr_gamma ** (i // step))
    return optimizer, scheduler


class OOGNetModule(L.LightningModule):
    """One training stage of OOGNet (4.6.3) with mAPg (4.7.3) on validation and test.

    ``stage``: ``"rpn"`` (streams + RPN; ROI heads frozen and skipped) or ``"end_to_end"``.
    ``optimizer``: ``"sgd"`` with ``lr``/``momentum`` (4.6.3) or ``"adamw"`` (the CPU
    profile's random start; ``momentum`` unused); the rate is multiplied by ``lr_gamma``
    every ``lr_step_iters`` optimiser steps, after a linear warm-up over ``warmup_iters``.
    ``run_config`` (the resolved run config) is stored in the hyper-parameters of every
    Lightning checkpoint. After a validation or test epoch, ``evaluation`` holds the
    evaluator's report.
    """

    def __init__(self, model: OOGNet, stage: str, lr: float = 1e-4, momentum: float = 0.9,
                 weight_decay: float = 0.0, lr_step_iters: int = 10_000, lr_gamma: float = 0.1,
                 optimizer: str = "sgd", warmup_iters: int = 0,
                 run_config: dict[str, Any] | None = None) -> None:
        super().__init__()
        if stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
        if optimizer not in OPTIMIZERS:
            raise ValueError(f"model.optimizer.name must be one of {OPTIMIZERS}, got "
                             f"{optimizer!r}")
        if lr <= 0 or lr_step_iters < 1 or warmup_iters < 0:
            raise ValueError("need lr > 0, lr_step_iters >= 1 and warmup_iters >= 0, got "
                             f"{lr}, {lr_step_iters}, {warmup_iters}")
        self.save_hyperparameters(ignore=["model"])
        self.model = model
        self.stage = stage
        for p in model.roi_heads.parameters():
            p.requires_grad_(stage == "end_to_end")
        self._pairs: list[tuple[GroundTruth, Predictions]] = []
        self.evaluation: GraspEvaluation | None = None

    def training_step(self, batch: Batch, batch_idx: int) -> Tensor:
        rgb, depth, targets = split_batch(batch)
        losses = (rpn_losses(self.model, rgb, depth, targets) if self.stage == "rpn"
                  else self.model(rgb, depth, targets))
        loss = sum(losses.values())
        n = len(batch)
        self.log_dict({f"{self.stage}/{k}": v for k, v in losses.items()}, batch_size=n)
        self.log(f"{self.stage}/loss", loss, prog_bar=True, batch_size=n)
        self.log("lr", self.optimizers().param_groups[0]["lr"], batch_size=n)
        return loss

    def _collect(self, batch: Batch) -> None:
        rgb, depth, _ = split_batch(batch)
        detections = self.model(rgb, depth)
        self._pairs.extend((ground_truth_of(s), predictions_of(d))
                           for s, d in zip(batch, detections, strict=True))

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        self._collect(batch)

    def test_step(self, batch: Batch, batch_idx: int) -> None:
        self._collect(batch)

    def _evaluate(self, prefix: str) -> None:
        gts, preds = zip(*self._pairs, strict=True) if self._pairs else ((), ())
        self._pairs.clear()
        ev = evaluate(gts, preds)
        self.evaluation = ev
        self.log_dict({f"{prefix}_mapg": ev.mapg, f"{prefix}_detection_map": ev.detection_map,
                       f"{prefix}_top1_grasp_success": ev.top1_grasp_success})

    def on_validation_epoch_end(self) -> None:
        self._evaluate("val")

    def on_test_epoch_end(self) -> None:
        self._evaluate("test")

    def configure_optimizers(self) -> dict[str, Any]:
        hp = self.hparams
        optimizer, scheduler = optimizer_and_schedule(
            [p for p in self.model.parameters() if p.requires_grad], hp.optimizer, hp.lr,
            hp.momentum, hp.weight_decay, hp.warmup_iters, hp.lr_step_iters, hp.lr_gamma)
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}


class GraspTrainingData(GraspDataModule):
    """:class:`GraspDataModule` (4:1 train/test split, 4.6.3) whose training split gives up
    ``val_fraction`` of its images to a validation set for checkpoint selection, optionally
    capped at ``max_train_images`` (CPU runs). Validation images are not augmented."""

    def __init__(self, root: str | os.PathLike[str], val_fraction: float = 0.1,
                 max_train_images: int | None = None, **kwargs: Any) -> None:
        super().__init__(root, **kwargs)
        if not 0 < val_fraction < 1:
            raise ValueError(f"data.val_fraction must be in (0, 1), got {val_fraction}")
        if max_train_images is not None and max_train_images < 1:
            raise ValueError(f"data.max_train_images must be >= 1 or null, got {max_train_images}")
        self.val_fraction, self.max_train_images = val_fraction, max_train_images
        self.val_set: GraspDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        super().setup(stage)
        assert self.train_set is not None
        fit_ids, val_ids = split_image_ids(self.train_set.image_ids, self.seed,
                                           1 - self.val_fraction)
        if not fit_ids or not val_ids:
            raise ValueError(f"{self.root}: {len(self.train_set)} training images are too few "
                             f"for data.val_fraction={self.val_fraction}")
        self.train_set = GraspDataset(self.root, fit_ids[:self.max_train_images],
                                      transform=self.train_set.transform)
        self.val_set = GraspDataset(self.root, val_ids)

    def val_dataloader(self) -> Any:
        return self._loader(self.val_set, shuffle=False)

    def class_names(self) -> list[str]:
        """Category names in label order 1..K; raises unless the ids are exactly 1..K."""
        assert self.test_set is not None, "call setup() first"
        cats = sorted(self.test_set.categories.items())
        if [c for c, _ in cats] != list(range(1, len(cats) + 1)):
            raise ValueError(f"{self.root}/annotations.json: category ids must be 1..K, got "
                             f"{[c for c, _ in cats]}")
        return [name for _, name in cats]


def build_datamodule(cfg_data: DictConfig, seed: int) -> GraspTrainingData:
    """The datamodule of a ``configs/data/grasp*.yaml`` group; ``augment: null`` turns off the
    augmentation of 4.6.2, otherwise its keys are :class:`AugmentConfig` fields."""
    root = Path(cfg_data.root)
    if not (root / "annotations.json").is_file():
        raise FileNotFoundError(f"data.root={root}: no annotations.json there; render a dataset "
                                f"with scripts/make_grasp_dataset.py --out {root}")
    aug = cfg_data.get("augment")
    augment = None if aug is None else AugmentConfig(**{
        k: tuple(v) if OmegaConf.is_list(v) else v for k, v in aug.items()})
    return GraspTrainingData(root, val_fraction=cfg_data.val_fraction,
                             max_train_images=cfg_data.get("max_train_images"),
                             batch_size=cfg_data.batch_size, seed=seed,
                             train_fraction=cfg_data.train_fraction, augment=augment,
                             num_workers=cfg_data.num_workers)


def resolve_anchor_sizes(cfg_model: DictConfig, train_set: GraspDataset | None,
                         ) -> tuple[float, float, float]:
    """The RPN's 3 anchor scales (px of the network input; 4.4.1 gives their number, not their
    sizes) from ``model.anchor_sizes``: ``profile`` (the profile's scaled Faster R-CNN sizes,
    :data:`oognet.model.model.PROFILE_DEFAULTS`), ``fit`` (quantiles of ``train_set``'s object
    sizes, :func:`oognet.model.rpn.fit_anchor_sizes`) or a list of 3 sizes."""
    value = cfg_model.anchor_sizes
    if "anchor_sizes" in cfg_model.profile:
        raise ValueError("set the anchors with model.anchor_sizes, not model.profile.anchor_sizes")
    opts = {**PROFILE_DEFAULTS[cfg_model.backbone], **cfg_model.profile}
    if value == "profile":
        sizes = list(opts["anchor_sizes"])
    elif value == "fit":
        if train_set is None:
            raise ValueError("model.anchor_sizes=fit needs the training set to fit the anchors to")
        boxes = [torch.as_tensor(t["boxes"]) for t in training_targets(train_set)]
        shapes = [(int(train_set.image_info(i)["height"]), int(train_set.image_info(i)["width"]))
                  for i in range(len(train_set))]
        return fit_anchor_sizes(boxes, shapes, int(opts["min_size"]), int(opts["max_size"]))
    else:
        sizes = list(value) if OmegaConf.is_list(value) else []
    if len(sizes) != 3 or not all(isinstance(v, int | float) and v > 0 for v in sizes):
        raise ValueError(f"model.anchor_sizes must be 'profile', 'fit' or 3 positive sizes in "
                         f"px, got {value!r}")
    return float(sizes[0]), float(sizes[1]), float(sizes[2])


def build_model(cfg_model: DictConfig, class_names: list[str],
                train_set: GraspDataset | None = None) -> OOGNet:
    """OOGNet from a ``configs/model/oognet*.yaml`` group (4.4, 4.6.2); ``train_set`` is what
    ``model.anchor_sizes=fit`` fits the anchors to (:func:`resolve_anchor_sizes`).

    ``pretrained: true`` needs ``weights_path`` to be an existing file (torchvision's ImageNet
    state dict); ``pretrained: false`` is the explicit random start and ignores the path.
    """
    weights_path = None
    if cfg_model.pretrained:
        weights_path = Path(str(cfg_model.weights_path))
        if not weights_path.is_file():
            raise FileNotFoundError(
                f"model.weights_path={weights_path} does not exist. Save torchvision's ImageNet "
                f"{cfg_model.backbone} state dict there (torch.save(torchvision.models."
                f"{cfg_model.backbone}(weights='IMAGENET1K_V1').state_dict(), path) on a machine "
                f"with internet access), or pass model.pretrained=false to train from random "
                f"weights explicitly.")
    return oognet(len(class_names), backbone=cfg_model.backbone, weights_path=weights_path,
                  pretrained=bool(cfg_model.pretrained), angle_encoding=cfg_model.angle_encoding,
                  class_names=class_names, anchor_sizes=resolve_anchor_sizes(cfg_model, train_set),
                  box_weight=float(cfg_model.loss.box_weight),  # λ, λ' of eq. 4.8
                  grasp_weight=float(cfg_model.loss.grasp_weight), box_head=cfg_model.box_head,
                  grasp_target=cfg_model.loss.grasp_target, grasp_output=cfg_model.grasp_output,
                  angle_bins=int(cfg_model.angle_bins),
                  **OmegaConf.to_container(cfg_model.profile))


def training_targets(dataset: GraspDataset) -> list[dict[str, Tensor]]:
    """Un-augmented targets of every image of ``dataset`` (for :func:`fit_target_stats` and
    fitted anchors), from its annotations without reading the images."""
    return [{k: torch.as_tensor(v) for k, v in dataset.target(i).items()}
            for i in range(len(dataset))]


def _logger(cfg_logger: DictConfig | None, stage: str) -> Any:
    """The configured logger for one stage (``False``: none)."""
    if cfg_logger is None or not cfg_logger.get("_target_"):
        return False
    return instantiate(cfg_logger, name=stage)


def cfg_job(cfg: DictConfig) -> DictConfig:
    """``cfg`` without Hydra's own node (what ``config_resolved.yaml`` holds)."""
    return OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])


def fit_stage(cfg: DictConfig, model: OOGNet, stage: str, data: GraspTrainingData,
              output_dir: Path) -> tuple[OOGNetModule, Any, ModelCheckpoint | None]:
    """Train ``model`` in place for one stage; returns the module, trainer and the
    best-by-val-mAPg checkpoint callback (end-to-end stage only)."""
    opt = cfg.model.optimizer
    module = OOGNetModule(model, stage, lr=opt.lr, momentum=opt.momentum,
                          weight_decay=opt.weight_decay, lr_step_iters=opt.lr_step_iters,
                          lr_gamma=opt.lr_gamma, optimizer=opt.get("name", "sgd"),
                          warmup_iters=opt.get("warmup_iters", 0),
                          run_config=OmegaConf.to_container(cfg_job(cfg), resolve=True))
    ckpt = None
    extra: dict[str, Any] = {"limit_val_batches": 0, "enable_checkpointing": False}
    if stage == "end_to_end":
        ckpt = ModelCheckpoint(dirpath=output_dir / "checkpoints", filename="best",
                               monitor="val_mapg", mode="max", save_top_k=1,
                               enable_version_counter=False)
        extra = {"callbacks": [ckpt]}
    trainer = instantiate(cfg.trainer, max_epochs=int(cfg.model.epochs[stage]),
                          logger=_logger(cfg.get("logger"), stage),
                          plugins=[AtomicCheckpointIO()], default_root_dir=str(output_dir),
                          **extra)
    trainer.fit(module, datamodule=data)
    return module, trainer, ckpt


@dataclass
class GraspResult:
    """What a grasp run measured: the ``metrics.csv`` row and the Markdown table."""

    row: dict[str, Any]
    evaluation: GraspEvaluation
    table: str


def _pct(x: float) -> float:
    return round(100 * x, 2) if math.isfinite(x) else float("nan")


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


def write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Rows with the same keys as CSV, atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return atomic_write_text(path, buf.getvalue())


def run_grasp_experiment(cfg: DictConfig, output_dir: Path) -> GraspResult:
    """Train OOGNet in the two stages of 4.6.3, pick the best epoch by validation mAPg, test on
    the held-out 20 % and write the outputs listed in the module docstring."""
    output_dir = Path(output_dir)
    atomic_write_text(output_dir / "config_resolved.yaml",
                      OmegaConf.to_yaml(cfg_job(cfg), resolve=True))
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    assert data.train_set is not None and data.val_set is not None and data.test_set is not None
    model = build_model(cfg.model, data.class_names(), data.train_set)
    log.info("OOGNet anchor sizes (px of the %s px input): %s", model.config["min_size"],
             model.config["anchor_sizes"])
    # 4.4.3: regression targets normalised with statistics of the training set.
    model.set_target_stats(fit_target_stats(training_targets(data.train_set),
                                            model.roi_heads.grasp_coder, seed=cfg.seed))
    start = time.perf_counter()
    fit_stage(cfg, model, "rpn", data, output_dir)
    module, trainer, ckpt = fit_stage(cfg, model, "end_to_end", data, output_dir)
    train_s = time.perf_counter() - start
    best = ckpt.best_model_path if ckpt is not None else ""  # empty under fast_dev_run
    if best:
        # Our own checkpoint file (it holds the run config, not only tensors).
        module.load_state_dict(torch.load(best, map_location="cpu", weights_only=False)
                               ["state_dict"])
    best_val = float(ckpt.best_model_score) if ckpt is not None and best else float("nan")
    trainer.test(module, datamodule=data, verbose=False)
    ev = module.evaluation
    assert ev is not None
    run_config = OmegaConf.to_container(cfg_job(cfg), resolve=True)
    export = save_oognet(model.cpu().eval(), output_dir / "oognet.pt", run_config=run_config)
    program = export_oognet(model, output_dir / "oognet.torchscript.pt", run_config=run_config)
    row = {"experiment": cfg.experiment_name, "seed": int(cfg.seed),
           "n_train": len(data.train_set), "n_val": len(data.val_set),
           "n_test": len(data.test_set), "rpn_epochs": int(cfg.model.epochs.rpn),
           "end_to_end_epochs": int(cfg.model.epochs.end_to_end),
           "best_val_mapg": _pct(best_val), "test_mapg": _pct(ev.mapg),
           "test_detection_map": _pct(ev.detection_map),
           "test_detection_ap50": _pct(ev.detection_ap50),
           "test_top1_grasp_success": _pct(ev.top1_grasp_success),
           "train_s": round(train_s, 1), "checkpoint": best, "export": str(export),
           "program": str(program)}
    table = results_table(row, cfg.get("reference"))
    if latest_stage_log(output_dir / "logs", "end_to_end") is not None:
        plot_training_curves(output_dir / "logs", output_dir / "training_curves.png")
    write_csv(output_dir / "metrics.csv", [row])
    atomic_write_text(output_dir / "results.md", table)
    return GraspResult(row=row, evaluation=ev, table=table)


__all__ = ["AtomicCheckpointIO", "GraspResult", "GraspTrainingData", "OOGNetModule", "STAGES",
           "build_datamodule", "build_model", "optimizer_and_schedule", "resolve_anchor_sizes",
           "rpn_losses", "run_grasp_experiment"]
