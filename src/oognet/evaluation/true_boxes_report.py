"""The true-box probe (:mod:`oognet.evaluation.true_boxes`) as Markdown and as a figure."""

from __future__ import annotations

import math
from typing import Any

from matplotlib.figure import Figure

from bcirun.tables import markdown_table
from oognet.evaluation.true_boxes import (
    ambiguity_by_class,
    ambiguity_correlations,
    correct_by_class,
)
from oognet.model.grasp_probe import OUTCOMES
from oognet.model.loss import GRASP_LOSS_PARTS


def num(v: float, digits: int = 1) -> str:
    """``v`` to ``digits`` decimals; a dash for NaN."""
    return "–" if isinstance(v, float) and math.isnan(v) else f"{v:.{digits}f}"


def markdown(rows: list[dict[str, Any]], n_images: int) -> str:
    """Outcome shares (rectangle metric, eq. 4.18) and grasp loss (eq. 4.9) per predictor."""
    head = ["predictor", "objects", *[f"{o} %" for o in OUTCOMES], "median angle error (°)",
            *[f"L {p}" for p in GRASP_LOSS_PARTS], "L nearest", "L best"]
    table = markdown_table(head, [
        [r["predictor"], str(r["objects"]),
         *[num(r[f"{o.replace(' ', '_')}_pct"]) for o in OUTCOMES],
         num(r["median_angle_error_deg"]), *[num(r[f"loss_{p}"], 3) for p in GRASP_LOSS_PARTS],
         num(r["loss_nearest"], 3), num(r["loss_best"], 3)] for r in rows])
    return (f"Grasps on the true boxes of {n_images} held-out images (outcomes under the "
            f"rectangle metric, eq. 4.18; grasp loss, eq. 4.9, per object in normalised "
            f"units)\n\n{table}\n")


def per_class_markdown(rows: list[dict[str, Any]]) -> str:
    """Objects, the share of ambiguous training targets and the share grasped correctly (%)
    per class (rows) and predictor (columns)."""
    _, predictors, correct = correct_by_class(rows)
    ambiguous = ambiguity_by_class(rows)
    objects = {r["class"]: r["objects"] for r in rows}
    table = markdown_table(["class", "objects", "ambiguous", *predictors], [
        [c, n, num(ambiguous[c], 0), *(f"{correct[c, p]:.1f}" for p in predictors)]
        for c, n in objects.items()])
    correlations = "; ".join(f"{p} {num(rho, 2)}"
                             for p, rho in ambiguity_correlations(rows).items())
    return ("Correct grasps (%, rectangle metric, eq. 4.18) on the true boxes, per class; "
            "ambiguous: training objects whose nearest-rule target has a rectangle turned 30° "
            f"or more almost as near the box centre (%)\n\n{table}\n\nRank correlation "
            "(Spearman) across the classes of the ambiguous share with each predictor's lead "
            f"over the class mean in correct grasps: {correlations}\n")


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
