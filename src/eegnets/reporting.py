"""Tables and figures of a decoder evaluation: the per-subject table in the form of thesis
Table 4.2 (mean and standard deviation over runs) and a confusion-matrix plot.
The thesis' values, when given, stand in a separate reference column, never in ours.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bcirun.files import atomic_write  # noqa: E402
from bcirun.tables import markdown_table  # noqa: E402

METRICS: tuple[tuple[str, str, str], ...] = (
    ("ca", "CA(%)", "{:.2f}"), ("tpr", "TPR", "{:.2f}"), ("fpr", "FPR", "{:.2f}"),
    ("kappa", "κ", "{:.2f}"), ("ba", "BA", "{:.2f}"), ("auc", "AUC", "{:.2f}"),
    ("ct_s", "Time(s)", "{:.4f}"))
"""Rows of the subject table; BA and AUC (two-class decoders) are left out where no row has
them (tables of the chapter scripts, multi-class decoders)."""


def summarize_subjects(rows: Sequence[Mapping]) -> list[dict]:
    """Per-subject mean and std over runs of each metric, plus an ``Avg`` row (mean of the
    subject means, std across subjects). Where the rows carry ``n_test`` (test trials of
    the run's held-out unit), ``n_test_runs`` lists them per run ("45/45/44") and
    ``n_test`` is their mean, so that a table shows what each score was measured on."""
    subjects = sorted({r["subject"] for r in rows})
    counted = bool(rows) and all("n_test" in r for r in rows)
    out = []
    for s in subjects:
        runs = [r for r in rows if r["subject"] == s]
        entry: dict = {"subject": s, "n_runs": len(runs)}
        if counted:
            entry["n_test"] = float(np.mean([r["n_test"] for r in runs]))
            entry["n_test_runs"] = "/".join(str(int(r["n_test"])) for r in runs)
        for key, _, _ in METRICS:
            vals = np.array([r.get(key, np.nan) for r in runs], dtype=float)
            entry[key], entry[f"{key}_std"] = float(vals.mean()), float(vals.std())
        out.append(entry)
    avg: dict = {"subject": "Avg", "n_runs": len(rows)}
    if counted:
        avg["n_test"] = float(np.mean([e["n_test"] for e in out]))
        avg["n_test_runs"] = ""
    for key, _, _ in METRICS:
        vals = np.array([e[key] for e in out])
        avg[key], avg[f"{key}_std"] = float(vals.mean()), float(vals.std())
    return [*out, avg]


def subject_table_markdown(summary: Sequence[Mapping], title: str,
                           reference: Mapping | None = None) -> str:
    """Table 4.2 layout: a row per metric, a column per subject, ``Avg``, and optionally the
    thesis' average as a reference column. CA carries ``(± std over runs)``. A last row
    gives the test trials of each run's held-out unit (``Avg``: mean per run), where the
    summary has them."""
    header = ["Metric", *[f"Sub {e['subject']}" if e["subject"] != "Avg" else "Avg"
                          for e in summary]]
    if reference:
        header.append(f"Thesis ({reference.get('source', 'reference')})")
    rows = []
    for key, label, fmt in METRICS:
        if all(np.isnan(e[key]) for e in summary):
            continue
        cells = [label]
        for e in summary:
            cell = fmt.format(e[key])
            if key == "ca":
                cell += f" (±{e['ca_std']:.2f})"
            cells.append(cell)
        if reference:
            ref = reference.get(key)
            cells.append("–" if ref is None else fmt.format(ref))
        rows.append(cells)
    if all("n_test" in e for e in summary):
        rows.append(["Test trials/run", *[e["n_test_runs"] or f"{e['n_test']:.1f}"
                                          for e in summary], *(["–"] if reference else [])])
    return f"**{title}**\n\n{markdown_table(header, rows)}\n"


def plot_confusion(cm: np.ndarray, class_names: Sequence[str], path: str | Path,
                   title: str, show_rejected: bool = True) -> Path:
    """Save a row-normalised confusion matrix (counts annotated). ``cm`` is (K, K + 1), the
    last column holding rejected ("no MI") trials, shown when ``show_rejected``."""
    cm = np.asarray(cm)
    if not show_rejected:
        cm = cm[:, : len(class_names)]
    cols = list(class_names) + (["rejected"] if show_rejected else [])
    frac = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(1.2 * len(cols) + 2, 1.1 * len(class_names) + 1.5))
    im = ax.imshow(frac, vmin=0, vmax=1, cmap="Blues")
    for i in range(cm.shape[0]):
        for j in range(cm.shape[1]):
            ax.text(j, i, f"{frac[i, j]:.2f}\n({cm[i, j]})", ha="center", va="center",
                    color="white" if frac[i, j] > 0.5 else "black", fontsize=8)
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(class_names)), class_names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(textwrap.fill(title, 40), fontsize=10)
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=120, format="png"))
    plt.close(fig)
    return Path(path)
