"""Training curves of an OOGNet run (4.6.3): the losses of both stages per optimiser step and
the validation mAPg (4.7.3) per end-to-end epoch, read from Lightning's CSV logs.

Lightning's ``CSVLogger`` writes ``<logs>/<stage>/version_<n>/metrics.csv`` with one row per
logged step or epoch and a column per logged name (blank where a row does not log it).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

STAGES = ("rpn", "end_to_end")  # 4.6.3, in training order; each logs under <logs>/<stage>/
LOSS_SUFFIXES = ("loss", "loss_objectness", "loss_rpn_box_reg", "loss_classifier",
                 "loss_box_reg", "loss_grasp")


def read_metrics_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a Lightning CSV log as float arrays (NaN where a row has no value)."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no logged rows")
    return {k: np.array([float(r[k]) if r[k] not in ("", None) else math.nan for r in rows])
            for k in rows[0]}


def latest_stage_log(logs_dir: str | Path, stage: str) -> Path | None:
    """The newest ``metrics.csv`` of one stage under ``logs_dir`` (None if it has none)."""
    found = sorted(Path(logs_dir, stage).glob("version_*/metrics.csv"),
                   key=lambda p: int(p.parent.name.split("_")[1]))
    return found[-1] if found else None


def epoch_mean_losses(logs_dir: str | Path) -> list[float]:
    """Mean training loss per epoch, the ``rpn`` stage's epochs first, then ``end_to_end``'s
    (each stage's own total: the RPN losses, then those plus eq. 4.8), over the logged steps
    of each epoch. The per-epoch form the Table 4.4 baselines record; empty without logs."""
    means: list[float] = []
    for stage in STAGES:
        log = latest_stage_log(logs_dir, stage)
        if log is None:
            continue
        m = read_metrics_csv(log)
        loss, epoch = m.get(f"{stage}/loss"), m["epoch"]
        if loss is None:
            raise ValueError(f"{log}: no {stage}/loss column")
        ok = np.isfinite(loss)
        means += [float(loss[ok & (epoch == e)].mean()) for e in np.unique(epoch[ok])]
    return means


def _smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Running mean over ``window`` points (the first points average what exists)."""
    c = np.cumsum(np.insert(y, 0, 0.0))
    n = np.minimum(np.arange(1, len(y) + 1), window)
    return (c[1:] - c[np.arange(1, len(y) + 1) - n]) / n


def plot_training_curves(logs_dir: str | Path, path: str | Path, smooth: int = 10) -> Path:
    """Save the loss curves of the ``rpn`` and ``end_to_end`` stages (running mean over
    ``smooth`` steps, end-to-end steps counted after the RPN stage) and the validation
    mAPg per epoch to ``path`` (PNG). Raises if neither stage has a log."""
    stages = {s: latest_stage_log(logs_dir, s) for s in STAGES}
    if not any(stages.values()):
        raise FileNotFoundError(f"{logs_dir}: no rpn/ or end_to_end/ CSV logs "
                                "(train with logger=csv)")
    fig = Figure(figsize=(11, 4))
    ax_loss, ax_val = fig.subplots(1, 2)
    step_offset = 0.0
    for stage, log in stages.items():
        if log is None:
            continue
        m = read_metrics_csv(log)
        steps = m["step"] + step_offset
        for suffix in LOSS_SUFFIXES:
            y = m.get(f"{stage}/{suffix}")
            ok = np.isfinite(y) if y is not None else None
            if ok is None or not ok.any():
                continue
            ax_loss.plot(steps[ok], _smooth(y[ok], smooth), lw=2 if suffix == "loss" else 1,
                         label=f"{stage} {suffix}")
        if "val_mapg" in m and np.isfinite(m["val_mapg"]).any():
            ok = np.isfinite(m["val_mapg"])
            ax_val.plot(m["epoch"][ok] + 1, 100 * m["val_mapg"][ok], "o-", label="val mAPg")
        if np.isfinite(steps).any():
            step_offset = float(np.nanmax(steps)) + 1
    ax_loss.set(xlabel="optimiser step", ylabel="loss", yscale="log",
                title=f"training losses (running mean of {smooth})")
    ax_loss.legend(fontsize=7)
    ax_val.set(xlabel="end-to-end epoch", ylabel="mAPg (%)", title="validation mAPg (4.7.3)")
    ax_val.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path
