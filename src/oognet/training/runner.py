"""The one runner of the detector experiments (OOGNet, Mask R-CNN): seed, data, model, the
training stages, the best epoch, the test, and the run folder's files.

A :class:`DetectorTask` says what differs per detector (model, stages, scores, saved files,
table); :func:`run_detector` does the rest and writes, in ``output_dir``:
``config_resolved.yaml`` (the run config without Hydra's node), ``checkpoints/best.ckpt``
(Lightning, atomic; the best epoch of the last stage by its validation score),
``metrics.csv`` (one row: the data sizes, the task's scores, measurements, ``train_s``, the
checkpoint and the saved files) and ``results.md`` (the task's table).

Under DDP (``trainer=ddp``) every rank runs :func:`run_detector` (Lightning starts the other
ranks as copies of the command, or the cluster starts them); the ranks train and test
together, and only rank zero measures, saves and writes the run's files.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import torch
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf
from torch import nn

from bcirun.checkpoint_io import AtomicCheckpointIO
from bcirun.files import atomic_write_text
from bcirun.tables import write_csv
from oognet.data.datamodule import GraspTrainingData, build_datamodule
from oognet.training.module import DetectorModule


@dataclass(frozen=True)
class Stage:
    """One ``trainer.fit`` of a run: its name (the logger's), epochs, and the validation
    score its best epoch is kept by (``None``: no validation and no checkpoint)."""

    name: str
    epochs: int
    monitor: str | None = None


@dataclass
class DetectorResult:
    """What a detector run measured: the ``metrics.csv`` row, the Markdown table, the test
    evaluation and the objective (the row's value that ``train.py`` returns). On DDP ranks
    other than zero the row holds the data sizes and scores only, and the table is empty."""

    row: dict[str, Any]
    table: str
    evaluation: Any
    objective: float


class DetectorTask:
    """What one detector adds to :func:`run_detector`; ``objective`` names the row key that
    the run returns."""

    objective: str

    def build_model(self, cfg: DictConfig, data: GraspTrainingData) -> nn.Module:
        """The untrained model (``data`` is set up)."""
        raise NotImplementedError

    def stages(self, cfg: DictConfig) -> list[Stage]:
        """The training stages, in order; the best epoch of the last one by its ``monitor`` is
        tested (without a monitor, its last epoch)."""
        raise NotImplementedError

    def module(self, cfg: DictConfig, model: nn.Module, stage: Stage,
               run_config: dict[str, Any]) -> DetectorModule:
        """The Lightning module that trains ``model`` in ``stage``."""
        raise NotImplementedError

    def scores(self, cfg: DictConfig, evaluation: Any, best_val: float) -> dict[str, Any]:
        """The row's epochs and scores from the test ``evaluation`` and the best validation
        score (NaN without a checkpoint)."""
        raise NotImplementedError

    def starts_trained(self, cfg: DictConfig) -> bool:
        """Whether the model starts from a trained checkpoint of this project (then its test
        scores before training go into the row as ``start_*``); false by default."""
        return False

    def measure(self, cfg: DictConfig, model: nn.Module,
                data: GraspTrainingData) -> dict[str, Any]:
        """Measurements of the trained model for the row (none by default)."""
        return {}

    def save(self, model: nn.Module, output_dir: Path,
             run_config: dict[str, Any]) -> dict[str, str]:
        """Write the trained model's files; their paths for the row."""
        raise NotImplementedError

    def table(self, row: dict[str, Any], reference: DictConfig | None) -> str:
        """The Markdown table of ``row``, with the thesis' ``reference`` values."""
        raise NotImplementedError

    def finish(self, output_dir: Path) -> None:
        """Anything written after the table (nothing by default)."""


def percent(x: float) -> float:
    """A fraction as % with 2 decimals (NaN stays NaN)."""
    return round(100 * x, 2) if math.isfinite(x) else float("nan")


def cfg_job(cfg: DictConfig) -> DictConfig:
    """``cfg`` without Hydra's own node (what ``config_resolved.yaml`` holds)."""
    return OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])


def pretrained_weights_path(cfg_model: DictConfig, how_to_get: str) -> Path | None:
    """``model.weights_path`` when ``model.pretrained`` (``None`` otherwise); a missing file
    raises ``FileNotFoundError`` naming the field, ``how_to_get`` it and the opt-out."""
    if not cfg_model.pretrained:
        return None
    path = Path(str(cfg_model.weights_path))
    if not path.is_file():
        raise FileNotFoundError(f"model.weights_path={path} does not exist. {how_to_get}, or "
                                f"pass model.pretrained=false to train from random weights "
                                f"explicitly.")
    return path


def is_rank_zero() -> bool:
    """True in the process that writes a run's files: the only one, or DDP's global rank 0
    (from the launcher's environment before the first fit, from the strategy after it)."""
    return getattr(rank_zero_only, "rank", 0) == 0


def stage_logger(cfg_logger: DictConfig | None, name: str) -> Any:
    """The configured logger of one stage, named ``name`` (``False``: none)."""
    if cfg_logger is None or not cfg_logger.get("_target_"):
        return False
    return instantiate(cfg_logger, name=name)


def fit_stage(cfg: DictConfig, module: DetectorModule, stage: Stage, data: GraspTrainingData,
              output_dir: Path) -> tuple[Any, ModelCheckpoint | None]:
    """Train ``module`` for one stage with the configured trainer; returns the trainer and
    the checkpoint callback of the best epoch by ``stage.monitor`` (``None`` without one)."""
    ckpt = None
    extra: dict[str, Any] = {"limit_val_batches": 0, "enable_checkpointing": False}
    if stage.monitor is not None:
        ckpt = ModelCheckpoint(dirpath=output_dir / "checkpoints", filename="best",
                               monitor=stage.monitor, mode="max", save_top_k=1,
                               enable_version_counter=False)
        extra = {"callbacks": [ckpt]}
    trainer = instantiate(cfg.trainer, max_epochs=stage.epochs,
                          logger=stage_logger(cfg.get("logger"), stage.name),
                          plugins=[AtomicCheckpointIO()], default_root_dir=str(output_dir),
                          **extra)
    trainer.fit(module, datamodule=data)
    return trainer, ckpt


def test_before_training(cfg: DictConfig, task: DetectorTask, model: nn.Module,
                         data: GraspTrainingData, run_config: dict[str, Any],
                         output_dir: Path) -> dict[str, Any]:
    """The test scores of ``model`` as it starts, for a run that fine-tunes a trained one:
    the task's ``test_*`` scores renamed ``start_*``, on the same test split."""
    module = task.module(cfg, model, task.stages(cfg)[0], run_config)
    tester = instantiate(cfg.trainer, logger=False, enable_checkpointing=False,
                         default_root_dir=str(output_dir))
    tester.test(module, datamodule=data, verbose=False)
    scores = task.scores(cfg, module.evaluation, float("nan"))
    return {"start_" + k.removeprefix("test_"): v for k, v in scores.items()
            if k.startswith("test_")}


def run_detector(cfg: DictConfig, output_dir: Path, task: DetectorTask) -> DetectorResult:
    """Train ``task``'s model through its stages, keep the best epoch of the last stage, test
    it on the held-out 20 % and write the files of the module docstring.

    Parameters
    ----------
    cfg : DictConfig
        The composed run config (``data`` a ``configs/data/grasp*.yaml`` group).
    output_dir : Path
        The run folder.
    task : DetectorTask
        The detector.

    Returns
    -------
    DetectorResult
    """
    output_dir = Path(output_dir)
    run_config = OmegaConf.to_container(cfg_job(cfg), resolve=True)
    if is_rank_zero():
        atomic_write_text(output_dir / "config_resolved.yaml",
                          OmegaConf.to_yaml(cfg_job(cfg), resolve=True))
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    assert data.train_set is not None and data.val_set is not None and data.test_set is not None
    model = task.build_model(cfg, data)
    start_row = test_before_training(cfg, task, model, data, run_config, output_dir) \
        if task.starts_trained(cfg) else {}
    start = time.perf_counter()
    for stage in task.stages(cfg):
        module = task.module(cfg, model, stage, run_config)
        trainer, ckpt = fit_stage(cfg, module, stage, data, output_dir)
    train_s = time.perf_counter() - start
    best = ckpt.best_model_path if ckpt is not None else ""  # empty under fast_dev_run
    if best:
        # Our own checkpoint file (it holds the run config, not only tensors).
        module.load_state_dict(torch.load(best, map_location="cpu", weights_only=False)
                               ["state_dict"])
    best_val = float(ckpt.best_model_score) if ckpt is not None and best else float("nan")
    trainer.test(module, datamodule=data, verbose=False)
    assert module.evaluation is not None
    row = {"experiment": cfg.experiment_name, "seed": int(cfg.seed),
           "n_train": len(data.train_set), "n_val": len(data.val_set),
           "n_test": len(data.test_set), **start_row,
           **task.scores(cfg, module.evaluation, best_val)}
    if not trainer.is_global_zero:  # the other DDP ranks hold the same scores, and stop here
        return DetectorResult(row=row, table="", evaluation=module.evaluation,
                              objective=row[task.objective])
    row.update(task.measure(cfg, model, data))
    row.update(train_s=round(train_s, 1), checkpoint=best)
    row.update(task.save(model, output_dir, run_config))
    table = task.table(row, cfg.get("reference"))
    task.finish(output_dir)
    write_csv(output_dir / "metrics.csv", [row])
    atomic_write_text(output_dir / "results.md", table)
    return DetectorResult(row=row, table=table, evaluation=module.evaluation,
                          objective=row[task.objective])
