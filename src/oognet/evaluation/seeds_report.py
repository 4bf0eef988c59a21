"""Table 4.4 over seeds as Markdown (summary, mAPg per seed, paired differences, the true-box
probe, learning rates and provenance) and as figures (one value per seed and row)."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.figure import Figure

from bcirun.tables import markdown_table
from oognet.evaluation.seeds import (
    METRICS,
    OOGNET,
    OOGNET_PREDICTOR,
    Rate,
    RunRecord,
    SeedComparison,
    combined,
    comparable_overrides,
    detector_rate,
    n_train,
    oognet_leads,
    oognet_rate,
    probed,
    t_interval,
)


def _fmt(x: float, digits: int = 1) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def rate_line(name: str, runs: Sequence[RunRecord], rate: Callable[[RunRecord], Rate]) -> str:
    """``name``'s learning rate (equal in all runs) and how each run came by it."""
    rates = [rate(r) for r in runs]
    hows = {x.how for x in rates}
    each = (f"each run: {rates[0].how}" if len(hows) == 1 else
            "; ".join(f"seed {r.seed}: {x.how}" for r, x in zip(runs, rates, strict=True)))
    return f"{name} learning rate: {rates[0].lr:g} in every run ({each})."


def difference_line(what: str, seeds: Sequence[int], diffs: Sequence[float]) -> str:
    """``what`` per seed, its mean and 95 % t interval (two seeds or more), and in how many
    seeds it is positive."""
    each = ", ".join(f"seed {s}: {d:+.1f}" for s, d in zip(seeds, diffs, strict=True))
    interval = ""
    if len(diffs) > 1:
        low, high = t_interval(diffs)
        interval = f", 95 % t-interval [{low:+.1f}, {high:+.1f}]"
    return (f"{what}: {each}; mean {np.mean(diffs):+.1f}{interval}; OOGNet ahead in "
            f"{sum(d > 0 for d in diffs)} of {len(diffs)} seeds.")


def true_boxes_markdown(runs: Sequence[RunRecord]) -> list[str]:
    """The true-box probe's section: correct shares per seed and OOGNet's paired leads."""
    with_probe, names = probed(runs)
    if not with_probe:
        return []
    out = ["", "Grasps on the true boxes (scripts/grasps_on_true_boxes.py; detection taken "
           "out): test objects grasped correctly (%) per seed:", "",
           markdown_table(["seed", *names],
                          [[r.seed, *(f"{r.true_boxes[p]:.1f}" for p in names)]
                           for r in with_probe])]
    if OOGNET_PREDICTOR in names:
        seeds = [r.seed for r in with_probe]
        out += [""] + [difference_line(f"OOGNet minus {p} on the true boxes (points)", seeds,
                                       oognet_leads(with_probe, p))
                       for p in names if p != OOGNET_PREDICTOR]
    unprobed = [str(r.seed) for r in runs if r.true_boxes is None]
    if unprobed:
        out += ["", f"Not probed on the true boxes: seed(s) {', '.join(unprobed)}."]
    return out


def images_line(runs: Sequence[RunRecord]) -> str:
    """Whether the runs saw the same image bytes (settings.json 'images_sha256'; the same
    annotations can come with different renders on different CPUs), per seed when not."""
    hashes = {r.seed: r.settings.get("images_sha256") for r in runs}
    if set(hashes.values()) == {None}:
        return "rendered images (SHA-256): not recorded."
    if len(set(hashes.values())) == 1:
        return "rendered images (SHA-256): the same in every run."
    listed = ", ".join(f"seed {s}: {h[:8] if h else 'not recorded'}"
                       for s, h in sorted(hashes.items()))
    return f"rendered images (SHA-256) differ between runs: {listed}."


def markdown(comparison: SeedComparison) -> str:
    """The summary, the per-seed mAPg and the paired comparison as Markdown."""
    runs, lines, pairs = comparison.runs, comparison.lines, comparison.pairs
    s = runs[0].settings
    overrides = " ".join(f"{k}={v}" for k, v in comparable_overrides(s).items())
    summary = markdown_table(
        ["Algorithm", "mAPg (%)", "thesis mAPg (%)", "fps", "thesis fps", "box AP50 (%)",
         "top-1 grasp (%)"],
        [[ln["algorithm"], cells[0], f"{ln['thesis_mapg']:.1f}", cells[1],
          f"{ln['thesis_fps']:.1f}", cells[2], cells[3]]
         for ln in lines
         for cells in [[f"{_fmt(ln[f'{m}_mean'])} ({_fmt(ln[f'{m}_sd'])}) "
                        f"[{_fmt(ln[f'{m}_min'])}, {_fmt(ln[f'{m}_max'])}]" for m in METRICS]]])
    keys = list(runs[0].rows)
    per_seed = markdown_table(["seed", *(runs[0].rows[k]["algorithm"] for k in keys)],
                              [[r.seed, *(f"{r.rows[k]['mapg']:.1f}" for k in keys)]
                               for r in runs])
    out = [f"# Table 4.4 over {len(runs)} seeds\n",
           f"Runs: {', '.join(f'{r.folder} (seed {r.seed})' for r in runs)}. Profile "
           f"{s['profile']}, {s['optimizer_steps']} optimiser steps, {n_train(s)} training "
           f"images; OOGNet overrides: {overrides or 'none'}. "
           "Mean (sample sd) [min, max] over seeds; thesis values from its Table 4.4.\n",
           summary, "", "mAPg (%) per seed:", "", per_seed]
    if pairs:
        out += ["", difference_line("OOGNet minus the best baseline of the same run (mAPg "
                                    "points)", [p["seed"] for p in pairs],
                                    [p["difference"] for p in pairs])]
    out += true_boxes_markdown(runs)
    out += ["", *([rate_line("OOGNet", runs, oognet_rate)] if OOGNET in runs[0].rows else []),
            *([rate_line("Faster R-CNN", runs, detector_rate)] if combined(runs[0]) else [])]
    loaded = [f"seed {r.seed}: {', '.join(v['algorithm'] for v in r.rows.values() if v['loaded'])}"
              for r in runs if any(v["loaded"] for v in r.rows.values())]
    if loaded:
        out += ["", "Loaded from the run's --checkpoint-dir instead of trained by it (trained "
                f"by an earlier invocation): {'; '.join(loaded)}."]
    versions = {json.dumps(r.settings.get("versions"), sort_keys=True) for r in runs}
    machines = {str(r.settings.get("machine")) for r in runs}
    same = "the same in every run" if len(versions) == 1 else "differ between runs"
    out += ["", f"Package versions of the scoring invocations: {same}; CPU: "
            f"{', '.join(sorted(machines))}; {images_line(runs)}", ""]
    return "\n".join(out)


def seed_figure(labels: Sequence[str], values: dict[int, Sequence[float]], ylabel: str,
                title: str) -> Figure:
    """One value per seed and label (dots; a line joins one seed's labels), the mean over
    seeds as a bar; ``values`` maps a seed to its values in the order of ``labels``."""
    fig = Figure(figsize=(1.8 + 1.9 * len(labels), 4.2))
    ax = fig.subplots()
    x = np.arange(len(labels))
    ax.bar(x, np.mean(list(values.values()), axis=0), width=0.5, color="0.85",
           label="mean over seeds")
    for seed, ys in values.items():
        ax.plot(x, ys, "o-", lw=1, label=f"seed {seed}")
    ax.set_xticks(x, [name.replace(" + ", "\n+ ").replace(" (its", "\n(its") for name in labels],
                  fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def mapg_figure(runs: Sequence[RunRecord]) -> Figure:
    """mAPg per seed and row."""
    keys = list(runs[0].rows)
    thesis = ", ".join(f"{runs[0].rows[k]['thesis_mapg']:.1f}" for k in keys)
    return seed_figure([runs[0].rows[k]["algorithm"] for k in keys],
                       {r.seed: [r.rows[k]["mapg"] for k in keys] for r in runs},
                       "test mAPg (%)", f"Table 4.4 over seeds (thesis, GPU + ImageNet: "
                                        f"{thesis} %)")


def true_boxes_figure(comparison: SeedComparison) -> Figure:
    """The share grasped correctly on the true boxes per seed and predictor."""
    names = comparison.predictors
    return seed_figure(names, {r.seed: [r.true_boxes[p] for p in names]
                               for r in comparison.probed},
                       "test objects grasped correctly on their true boxes (%)",
                       "Grasps on the true boxes over seeds (detection taken out)")
