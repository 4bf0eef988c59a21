"""Training of every model of Table 4.4 on the shared budget, or loading it from the
checkpoint cache (:mod:`oognet.evaluation.checkpoint_cache`): one Faster R-CNN per detector
learning rate, GR-ConvNet and FCGN with Adam, OOGNet per learning rate by its own runner; of
several rates the one of the best validation score is kept
(:mod:`oognet.evaluation.rate_selection`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from torch import nn

from bcirun.config import compose_run_config
from oognet.baselines.common import train_grasp_model
from oognet.baselines.detector import faster_rcnn, train_detector
from oognet.baselines.fcgn import FCGN
from oognet.baselines.grconvnet import GRConvNet
from oognet.data.dataset import GraspDataset
from oognet.evaluation.checkpoint_cache import Trained, load_or_train, load_or_train_oognet
from oognet.evaluation.inference import validation_box_ap50, validation_mapg
from oognet.evaluation.profiles import TableRow, model_key
from oognet.evaluation.rate_selection import select_rate
from oognet.evaluation.table_4_4_setup import OOGNET_LR, Run, weights_file


def median_plate_height_frac(dataset: GraspDataset) -> float:
    """Median ground-truth plate height h over ``max(H, W)`` of the training images:
    GR-ConvNet's constant height (see :class:`oognet.baselines.grconvnet.GRConvNet`)."""
    fracs = []
    for i in range(len(dataset)):
        s = dataset.raw(i)
        fracs.append(s["target"]["grasps"][:, 3] / max(s["rgb"].shape[:2]))
    return float(np.median(np.concatenate(fracs)))


def detector_recipe(cfg: Any, lr: float | None = None) -> dict[str, Any]:
    """Faster R-CNN trains with OOGNet's own optimiser and schedule (``model.optimizer``):
    the two are the same kind of two-stage detector, so one recipe keeps them comparable.
    ``lr`` replaces the learning rate (``--detector-lr``)."""
    opt = cfg.model.optimizer
    return {"optimizer": str(opt.get("name", "sgd")), "lr": float(opt.lr if lr is None else lr),
            "momentum": float(opt.momentum), "weight_decay": float(opt.weight_decay),
            "warmup_steps": int(opt.get("warmup_iters", 0)),
            "lr_step_steps": int(opt.lr_step_iters), "lr_gamma": float(opt.lr_gamma)}



def networks_run(row: TableRow, run: Run, trained: dict[str, Trained]) -> str:
    """What actually ran for ``row`` (the CPU profile swaps in smaller networks)."""
    p = run.profile
    if row.kind == "oognet":
        return f"OOGNet {trained['oognet'].model.config['backbone']}"
    grasp = (f"GR-ConvNet c={p.grconvnet_channels}, {run.options.grconvnet_loss} loss"
             if row.kind == "grconvnet" else f"FCGN {p.fcgn_backbones[row.fcgn_backbone]}")
    return f"Faster R-CNN {p.detector_backbone} + {grasp}"


@dataclass
class OOGNetRun:
    """The OOGNet kept for the table: its metrics row (``None`` when loaded), the record of
    its learning rate (``select_rate``) and the Hydra overrides it trained with."""

    row: dict[str, Any] | None
    selection: dict[str, Any]
    overrides: list[str]


def train_oognet(run: Run) -> tuple[Trained, OOGNetRun]:
    """OOGNet at each ``oognet_lr`` (or at its config's rate), trained or loaded, and the
    one of the best validation mAPg among several."""
    rates = run.options.oognet_lr or [None]
    candidates: dict[float, Trained] = {}
    runs: dict[float, tuple[dict[str, Any] | None, list[str]]] = {}  # rate -> row, overrides
    for lr in rates:
        name = "oognet" if len(rates) == 1 else f"oognet_lr{lr:g}"
        overrides = run.overrides if lr is None else [*run.overrides, f"{OOGNET_LR}={lr:g}"]
        # Composed just before training: the config resolves its output folder lazily.
        cfg = run.cfg if lr is None else compose_run_config(overrides, run.out / name)
        spec = {**run.base_spec, "overrides": [  # how it trained (trainer) is no matter
            o for o in overrides if not o.startswith(("trainer=", "trainer."))]}
        rate = float(cfg.model.optimizer.lr)
        candidates[rate], row = load_or_train_oognet(run.ckpt_dir, name, spec, cfg,
                                                     run.out / name, run.device)
        runs[rate] = row, overrides
    kept, selection = select_rate(
        "OOGNet", candidates, run.val_set, "val_mapg",
        lambda model, samples: validation_mapg(model, samples, run.device))
    row, overrides = runs[selection["lr"]]
    # "given" None: the config's rate
    return kept, OOGNetRun(row, {**selection, "given": run.options.oognet_lr}, overrides)


def train_models(run: Run, rows: Sequence[TableRow]
                 ) -> tuple[dict[str, Trained], OOGNetRun | None, dict[str, Any] | None]:
    """Every model the rows need, trained on the shared budget or loaded; the OOGNet kept
    (``None`` without its row); the detector's learning rate and how it was chosen (``None``
    without a combined row)."""
    options, p, device = run.options, run.profile, run.device
    progress = not options.no_progress
    trained: dict[str, Trained] = {}
    oognet = None
    selection = None

    def pre(backbone: str) -> dict[str, Any]:
        return {"pretrained": run.pretrained,
                "weights_path": str(weights_file(options, backbone)) if run.pretrained else None}

    def dense(row: TableRow) -> Callable[[nn.Module], list[float]]:
        return lambda m: train_grasp_model(m, run.train_set, row.modality, p.input_size,
                                           run.epochs, p.grasp_lr, run.batch_size, options.seed,
                                           progress, run.num_workers)

    if any(r.kind != "oognet" for r in rows):
        kw = {"num_classes": len(run.class_names), "backbone": p.detector_backbone,
              **pre(p.detector_backbone), **p.detector_overrides}
        rates = options.detector_lr or [None]
        candidates = {}
        for lr in rates:
            recipe = detector_recipe(run.cfg, lr)
            name = "detector.pt" if len(rates) == 1 else f"detector_lr{recipe['lr']:g}.pt"
            candidates[recipe["lr"]] = load_or_train(
                run.ckpt_dir / name,
                {**run.base_spec, "model": "faster_rcnn", **kw, "optimizer": recipe},
                lambda: faster_rcnn(**kw),
                lambda m, r=recipe: train_detector(
                    m, run.train_set, run.epochs, batch_size=run.batch_size, seed=options.seed,
                    num_workers=run.num_workers, progress=progress, **r), device)
        trained["detector"], selection = select_rate("Faster R-CNN", candidates, run.val_set,
                                                     "val_box_ap50", validation_box_ap50)
        selection["given"] = options.detector_lr  # None: OOGNet's recipe
    for r in rows:
        key = model_key(r, p)
        if key in trained:
            continue
        grasp_spec = {**run.base_spec, "modality": r.modality, "input_size": p.input_size,
                      "lr": p.grasp_lr}
        if r.kind == "grconvnet":
            kw = {"in_channels": 4, "channels": p.grconvnet_channels,
                  "plate_height_frac": median_plate_height_frac(run.train_set),
                  "balanced_loss": options.grconvnet_loss == "balanced"}
            trained[key] = load_or_train(run.ckpt_dir / f"{key}.pt",
                                         {**grasp_spec, "model": "grconvnet", **kw},
                                         lambda kw=kw: GRConvNet(**kw), dense(r), device)
        elif r.kind == "fcgn":
            used = p.fcgn_backbones[r.fcgn_backbone]
            kw = {"backbone": used, **pre(used), "num_anchor_angles": 6}
            trained[key] = load_or_train(run.ckpt_dir / f"{key}.pt",
                                         {**grasp_spec, "model": "fcgn", **kw},
                                         lambda kw=kw: FCGN(**kw), dense(r), device)
        else:
            trained[key], oognet = train_oognet(run)
    return trained, oognet, selection


