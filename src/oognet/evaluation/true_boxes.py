"""Grasps on the true boxes of a Table 4.4 run's held-out images: how good each model's grasps
are when detection is taken out (:mod:`oognet.model.grasp_probe`).

The run's ``settings.json`` names the dataset, the training and test image ids and the
checkpoint folder. Predictors, on the true box and class of every test object that has grasp
rectangles: OOGNet's grasp branch (its kept checkpoint) and the two that see only the box and
the class (the training images' mean target code, overall and per class); and Faster R-CNN +
GR-ConvNet's grasp model when its checkpoint is there, its grasps associated with the true
boxes by 4.7.3's rule (score > 0.25, centre nearest the box centre). Per class, each row also
carries the share of the class's training objects whose nearest-rule target is ambiguous in
orientation (:func:`oognet.model.grasp_probe.ambiguous_target_shares`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.stats import spearmanr

from oognet.baselines.association import associate
from oognet.baselines.common import predict_grasps
from oognet.baselines.grconvnet import GRConvNet
from oognet.data.dataset import GraspDataset, Sample
from oognet.model import OOGNet, load_oognet
from oognet.model.grasp_probe import (
    ProbeScore,
    ambiguous_target_shares,
    grasp_outcomes,
    per_class_rows,
    probe_rows,
    probe_true_boxes,
    true_boxes,
)

GRCONVNET_ROW = "Faster R-CNN + GR-ConvNet (its grasps, 4.7.3 association)"
GRCONVNET_KEYS = ("in_channels", "channels", "plate_height_frac", "balanced_loss")


def read_settings(run: Path) -> dict[str, Any]:
    """A Table 4.4 run's ``settings.json``, with the fields the probe needs."""
    path = run / "settings.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: --run must be a scripts/table_4_4.py output "
                                f"folder")
    settings = json.loads(path.read_text())
    missing = [k for k in ("dataset", "train_ids", "test_ids", "checkpoint_dir", "classes")
               if k not in settings]
    if missing:
        raise ValueError(f"{path} lacks {missing}; was it written by scripts/table_4_4.py?")
    return settings


def existing_dir(given: Path | None, recorded: str, what: str, flag: str) -> Path:
    """``given``, else the folder the run recorded; an error naming ``flag`` if absent."""
    path = given or Path(recorded)
    if not path.is_dir():
        raise FileNotFoundError(f"{what} {path} not found (the run recorded {recorded!r}); "
                                f"name it with {flag}")
    return path


def oognet_checkpoint(ckpt_dir: Path, settings: dict[str, Any]) -> Path:
    """The OOGNet the run kept: ``oognet.pt``, or ``oognet_lr<rate>.pt`` of the chosen rate."""
    single = ckpt_dir / "oognet.pt"
    if single.is_file():
        return single
    lr = (settings.get("oognet_lr") or {}).get("lr")
    chosen = ckpt_dir / f"oognet_lr{lr:g}.pt" if lr is not None else None
    if chosen is None or not chosen.is_file():
        raise FileNotFoundError(f"no OOGNet checkpoint in {ckpt_dir} (looked for oognet.pt"
                                f"{'' if chosen is None else f' and {chosen.name}'})")
    return chosen


def load_grconvnet(path: Path) -> tuple[GRConvNet, dict[str, Any]]:
    """GR-ConvNet from a Table 4.4 checkpoint and the settings it trained with."""
    payload = torch.load(path, map_location="cpu", weights_only=True)
    spec = payload["spec"]
    missing = [k for k in (*GRCONVNET_KEYS, "modality", "input_size") if k not in spec]
    if missing:
        raise ValueError(f"{path}: its spec lacks {missing}")
    model = GRConvNet(**{k: spec[k] for k in GRCONVNET_KEYS})
    model.load_state_dict(payload["state_dict"])
    return model.eval(), spec


def grconvnet_on_true_boxes(model: GRConvNet, spec: dict[str, Any], oognet: OOGNet,
                            samples: Iterable[Sample]) -> ProbeScore:
    """GR-ConvNet's grasps associated with each test object's true box (4.7.3); an object that
    the association leaves without a grasp counts as ``"no grasp"``."""
    grasps, rectangles, labels = [], [], []
    for s in samples:
        frame, _ = true_boxes(oognet, s)  # the same objects as OOGNet's rows
        g, scores = predict_grasps(model, [s], spec["modality"], int(spec["input_size"]))[0]
        p = associate(frame.boxes, frame.labels, torch.ones(len(frame.labels)), g, scores)
        grasps.extend(list(p.grasps) if len(p.boxes) else [None] * len(frame.labels))
        rectangles.extend(frame.rectangles)
        labels.append(frame.labels)
    outcomes, errors = grasp_outcomes(grasps, rectangles)
    return ProbeScore(outcomes, torch.cat(labels).numpy(), errors)


def samples(dataset: GraspDataset) -> Iterator[Sample]:
    """The dataset's samples one at a time (a full split would hold gigabytes of masks)."""
    return (dataset[i] for i in range(len(dataset)))


def correct_by_class(rows: list[dict[str, Any]]
                     ) -> tuple[list[str], list[str], dict[tuple[str, str], float]]:
    """:func:`~oognet.model.grasp_probe.per_class_rows` -> its classes and predictors in
    order, and the share grasped correctly (%) per (class, predictor)."""
    return (list(dict.fromkeys(r["class"] for r in rows)),
            list(dict.fromkeys(r["predictor"] for r in rows)),
            {(r["class"], r["predictor"]): r["correct_pct"] for r in rows})


def ambiguity_by_class(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Per-class rows with the ambiguity column -> each class's share of ambiguous training
    targets (%)."""
    return {r["class"]: r["ambiguous_targets_pct"] for r in rows}


def ambiguity_correlations(rows: list[dict[str, Any]], reference: str = "class mean"
                           ) -> dict[str, float]:
    """Per predictor but ``reference``, Spearman's rank correlation across the classes between
    the share of ambiguous training targets and the predictor's lead over ``reference`` in the
    share grasped correctly; NaN with fewer than 3 classes that have both. Negative: the
    predictor gains least over the class's one constant grasp where the targets are ambiguous
    (both sides move: where a class's rectangles come in several orientations, a constant angle
    also lies within 30° of one of them more often)."""
    classes, predictors, correct = correct_by_class(rows)
    ambiguous = ambiguity_by_class(rows)
    known = [c for c in classes if not math.isnan(ambiguous[c])]
    result = {}
    for p in predictors:
        if p == reference:
            continue
        lead = np.array([correct[c, p] - correct[c, reference] for c in known])
        varied = len(known) >= 3 and np.ptp(lead) > 0 and np.ptp([ambiguous[c] for c in known]) > 0
        result[p] = (float(spearmanr([ambiguous[c] for c in known], lead).statistic) if varied
                     else math.nan)
    return result


@dataclass
class TrueBoxProbe:
    """The probe of one run: one row per predictor, one per class and predictor (with the
    class's ambiguous share), and what it read."""

    rows: list[dict[str, Any]]
    class_rows: list[dict[str, Any]]
    dataset: Path
    oognet_checkpoint: Path
    grconvnet_checkpoint: Path | None
    n_test_images: int
    n_train_images: int
    source_run: dict[str, Any]


def probe_run(run: Path, root: Path | None = None, checkpoint_dir: Path | None = None
              ) -> TrueBoxProbe:
    """Score every predictor on the true boxes of run ``run``'s test images.

    Parameters
    ----------
    run : Path
        A ``scripts/table_4_4.py`` output folder.
    root, checkpoint_dir : Path, optional
        Replace the dataset and checkpoint folder the run recorded (e.g. when it was made from
        another working directory).

    Returns
    -------
    TrueBoxProbe
        The rows (:func:`oognet.model.grasp_probe.probe_rows`) and per-class rows.
    """
    settings = read_settings(run)
    root = existing_dir(root, settings["dataset"], "dataset", "--root")
    ckpt_dir = existing_dir(checkpoint_dir, settings["checkpoint_dir"], "checkpoint folder",
                            "--checkpoint-dir")
    oognet_path = oognet_checkpoint(ckpt_dir, settings)
    model = load_oognet(oognet_path)
    test = GraspDataset(root, settings["test_ids"])
    train = GraspDataset(root, settings["train_ids"])
    classes = settings["classes"]
    scores = probe_true_boxes(model, samples(test), samples(train), len(classes))
    grconvnet_path = ckpt_dir / "grconvnet.pt"
    if grconvnet_path.is_file():
        grconvnet, spec = load_grconvnet(grconvnet_path)
        scores[GRCONVNET_ROW] = grconvnet_on_true_boxes(grconvnet, spec, model, samples(test))
    ambiguous = ambiguous_target_shares(samples(train), len(classes))
    class_rows = [{**r, "ambiguous_targets_pct": float(ambiguous[classes.index(r["class"])])}
                  for r in per_class_rows(scores, classes)]
    return TrueBoxProbe(probe_rows(scores), class_rows, root, oognet_path,
                        grconvnet_path if grconvnet_path.is_file() else None, len(test),
                        len(train), settings)
