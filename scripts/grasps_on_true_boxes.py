"""Grasps on the true boxes of a Table 4.4 run's held-out images: how good each model's
grasps are when detection is taken out (``oognet.model.grasp_probe``).

    python scripts/grasps_on_true_boxes.py --run outputs/table_4_4/RUN \
        [--checkpoint-dir CKPT] [--root data/grasp_sim] [--out DIR]

``--run`` is a ``scripts/table_4_4.py`` output folder. Its ``settings.json`` names the dataset,
the training and test image ids and the checkpoint folder (``--root`` and ``--checkpoint-dir``
replace them, e.g. when the run was made from another working directory). Rows, on the true
box and class of every test object that has grasp rectangles:

* OOGNet's grasp branch (its kept checkpoint), and the two predictors that see only the box
  and the class (the training images' mean target code, overall and per class);
* Faster R-CNN + GR-ConvNet's grasp model when its checkpoint is there: its grasps associated
  with the true boxes by 4.7.3's rule (score > 0.25, centre nearest the box centre).

Printed and written into ``--out`` (default ``RUN/true_boxes``): ``grasps_on_true_boxes.csv``
and ``.md`` (outcome shares under the rectangle metric, eq. 4.18; OOGNet's grasp loss per part,
eq. 4.9), the same per class (``grasps_on_true_boxes_per_class.csv``; ``.md`` and ``.png``:
the share grasped correctly per class and predictor; each class also with the share of its
training objects whose nearest-rule target is ambiguous in orientation,
``oognet.model.grasp_probe.ambiguous_target_shares``) and ``settings.json`` (the arguments, the
source run's settings, this code's commit).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib.figure import Figure
from scipy.stats import spearmanr

from oognet.baselines.association import associate
from oognet.baselines.common import predict_grasps
from oognet.baselines.grconvnet import GRConvNet
from oognet.data.dataset import GraspDataset, Sample
from oognet.model import OOGNet, load_oognet
from oognet.model.grasp_probe import (
    OUTCOMES,
    ProbeScore,
    ambiguous_target_shares,
    grasp_outcomes,
    per_class_rows,
    probe_rows,
    probe_true_boxes,
    true_boxes,
)
from oognet.model.loss import GRASP_LOSS_PARTS
from oognet.provenance import code_version
from oognet.training import atomic_write, atomic_write_text, write_csv

GRCONVNET_ROW = "Faster R-CNN + GR-ConvNet (its grasps, 4.7.3 association)"
GRCONVNET_KEYS = ("in_channels", "channels", "plate_height_frac", "balanced_loss")


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", type=Path, required=True, help="a scripts/table_4_4.py output folder")
    ap.add_argument("--checkpoint-dir", type=Path, help="default: the run's checkpoint_dir")
    ap.add_argument("--root", type=Path, help="dataset folder; default: the run's dataset")
    ap.add_argument("--out", type=Path, help="default: RUN/true_boxes")
    ap.add_argument("--num-threads", type=int, default=2)
    return ap.parse_args(argv)


def read_settings(run: Path) -> dict[str, Any]:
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
    lr = settings.get("oognet_lr", {}).get("lr")
    chosen = ckpt_dir / f"oognet_lr{lr:g}.pt" if lr is not None else None
    if chosen is None or not chosen.is_file():
        raise FileNotFoundError(f"no OOGNet checkpoint in {ckpt_dir} (looked for oognet.pt"
                                f"{'' if chosen is None else f' and {chosen.name}'})")
    return chosen


def load_grconvnet(path: Path) -> tuple[GRConvNet, dict[str, Any]]:
    """GR-ConvNet from a ``scripts/table_4_4.py`` checkpoint and the settings it trained with."""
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


def num(v: float, digits: int = 1) -> str:
    """``v`` to ``digits`` decimals; a dash for NaN."""
    return "–" if isinstance(v, float) and math.isnan(v) else f"{v:.{digits}f}"


def markdown(rows: list[dict[str, Any]], n_images: int) -> str:
    head = ["predictor", "objects", *[f"{o} %" for o in OUTCOMES], "median angle error (°)",
            *[f"L {p}" for p in GRASP_LOSS_PARTS], "L nearest", "L best"]
    lines = [f"Grasps on the true boxes of {n_images} held-out images (outcomes under the "
             f"rectangle metric, eq. 4.18; grasp loss, eq. 4.9, per object in normalised units)",
             "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["predictor"], str(r["objects"]),
                 *[num(r[f"{o.replace(' ', '_')}_pct"]) for o in OUTCOMES],
                 num(r["median_angle_error_deg"]),
                 *[num(r[f"loss_{p}"], 3) for p in GRASP_LOSS_PARTS],
                 num(r["loss_nearest"], 3), num(r["loss_best"], 3)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def correct_by_class(rows: list[dict[str, Any]]
                     ) -> tuple[list[str], list[str], dict[tuple[str, str], float]]:
    """:func:`per_class_rows` -> its classes and predictors in order, and the share grasped
    correctly (%) per (class, predictor)."""
    return (list(dict.fromkeys(r["class"] for r in rows)),
            list(dict.fromkeys(r["predictor"] for r in rows)),
            {(r["class"], r["predictor"]): r["correct_pct"] for r in rows})


def ambiguity_by_class(rows: list[dict[str, Any]]) -> dict[str, float]:
    """:func:`per_class_rows` with the ambiguity column -> each class's share of ambiguous
    training targets (%)."""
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


def per_class_markdown(rows: list[dict[str, Any]]) -> str:
    """Objects, the share of ambiguous training targets and the share grasped correctly (%)
    per class (rows) and predictor (columns)."""
    _, predictors, correct = correct_by_class(rows)
    ambiguous = ambiguity_by_class(rows)
    objects = {r["class"]: r["objects"] for r in rows}
    lines = ["Correct grasps (%, rectangle metric, eq. 4.18) on the true boxes, per class; "
             "ambiguous: training objects whose nearest-rule target has a rectangle turned 30° "
             "or more almost as near the box centre (%)", "",
             "| class | objects | ambiguous | " + " | ".join(predictors) + " |",
             "|" + "---|" * (len(predictors) + 3)]
    lines += [f"| {c} | {n} | {num(ambiguous[c], 0)} | " + " | ".join(
        f"{correct[c, p]:.1f}" for p in predictors) + " |" for c, n in objects.items()]
    lines += ["", "Rank correlation (Spearman) across the classes of the ambiguous share with "
              "each predictor's lead over the class mean in correct grasps: " + "; ".join(
                  f"{p} {num(rho, 2)}" for p, rho in ambiguity_correlations(rows).items())]
    return "\n".join(lines) + "\n"


def per_class_figure(rows: list[dict[str, Any]]) -> Figure:
    """Horizontal bars of the share grasped correctly per class, one bar per predictor."""
    classes, predictors, correct = correct_by_class(rows)
    ambiguous = ambiguity_by_class(rows)
    fig = Figure(figsize=(7.0, 1.6 + 0.42 * len(classes)), layout="constrained")
    ax = fig.subplots()
    height = 0.8 / len(predictors)
    for i, p in enumerate(predictors):
        ax.barh([k + (i - (len(predictors) - 1) / 2) * height for k in range(len(classes))],
                [correct[c, p] for c in classes], height=height, label=p)
    ax.set_yticks(range(len(classes)), [f"{c} ({num(ambiguous[c], 0)} %)"
                                         for c in classes])
    ax.set_ylabel("class (ambiguous training targets)")
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("grasped correctly on the true box (%)")
    fig.legend(fontsize="small", loc="outside upper center", ncols=2)
    return fig


def samples(dataset: GraspDataset) -> Iterator[Sample]:
    """The dataset's samples one at a time (a full split would hold gigabytes of masks)."""
    return (dataset[i] for i in range(len(dataset)))


def main(argv: Sequence[str] | None = None) -> list[dict[str, Any]]:
    args = parse_args(argv)
    torch.set_num_threads(args.num_threads)
    start = time.perf_counter()
    settings = read_settings(args.run)
    root = existing_dir(args.root, settings["dataset"], "dataset", "--root")
    ckpt_dir = existing_dir(args.checkpoint_dir, settings["checkpoint_dir"], "checkpoint folder",
                            "--checkpoint-dir")
    out = args.out or args.run / "true_boxes"
    oognet_path = oognet_checkpoint(ckpt_dir, settings)
    model = load_oognet(oognet_path)
    test = GraspDataset(root, settings["test_ids"])
    train = GraspDataset(root, settings["train_ids"])
    scores = probe_true_boxes(model, samples(test), samples(train), len(settings["classes"]))
    grconvnet_path = ckpt_dir / "grconvnet.pt"
    if grconvnet_path.is_file():
        grconvnet, spec = load_grconvnet(grconvnet_path)
        scores[GRCONVNET_ROW] = grconvnet_on_true_boxes(grconvnet, spec, model, samples(test))
    rows = probe_rows(scores)
    table = markdown(rows, len(test))
    print(table)
    ambiguous = ambiguous_target_shares(samples(train), len(settings["classes"]))
    class_rows = [{**r, "ambiguous_targets_pct": float(ambiguous[settings["classes"].index(
        r["class"])])} for r in per_class_rows(scores, settings["classes"])]
    class_table = per_class_markdown(class_rows)
    print(class_table)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "grasps_on_true_boxes.csv", rows)
    atomic_write_text(out / "grasps_on_true_boxes.md", table)
    write_csv(out / "grasps_on_true_boxes_per_class.csv", class_rows)
    atomic_write_text(out / "grasps_on_true_boxes_per_class.md", class_table)
    figure = per_class_figure(class_rows)
    atomic_write(out / "grasps_on_true_boxes_per_class.png",
                 lambda path: figure.savefig(path, dpi=120, format="png"))
    record = {"arguments": {k: None if v is None else str(v) for k, v in vars(args).items()},
              "dataset": str(root), "oognet_checkpoint": str(oognet_path),
              "grconvnet_checkpoint": str(grconvnet_path) if grconvnet_path.is_file() else None,
              "n_test_images": len(test), "n_train_images": len(train),
              "code": code_version(), "seconds": round(time.perf_counter() - start, 1),
              "source_run": settings}
    atomic_write_text(out / "settings.json", json.dumps(record, indent=2, default=str))
    print(f"wrote {out}")
    return rows


if __name__ == "__main__":
    main()
