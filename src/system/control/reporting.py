"""Shared helpers of the table scripts: CLI options, decoder loading, CSV/Markdown, plots."""

from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from system.control.decoders import load_measured  # noqa: E402
from system.control.simulation import (  # noqa: E402
    LINK_LED_HZ,
    Decoders,
    Episode,
    SchemeParams,
    Summary,
    run_monte_carlo,
)

DECODER_NAMES = ("ssvep", "mi", "p300", "errp")


def base_parser(description: str, default_out: str, default_trials: int) -> argparse.ArgumentParser:
    """--out, --seed, --trials and one --<decoder>-metrics CSV option per decoder."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", type=Path, default=Path(default_out), help="output folder")
    ap.add_argument("--seed", type=int, default=0, help="random seed (recorded in run.json)")
    ap.add_argument("--trials", type=int, default=default_trials, help="3-link trials per cell")
    for name in DECODER_NAMES:
        ap.add_argument(
            f"--{name}-metrics",
            type=Path,
            default=None,
            help=f"metrics.csv (columns tpr, fpr[, ct_s]) of a trained {name} decoder",
        )
    return ap


def scheme_parser(description: str, default_out: str) -> argparse.ArgumentParser:
    """``base_parser`` plus the options of the scheme tables (2.15, 3.5): --decay (lambda of
    the proposed scheme, 1/s) and --baseline-reach-s (constant-speed schemes' reach time)."""
    ap = base_parser(description, default_out, default_trials=150)
    ap.add_argument("--decay", type=float, default=1.5, help="lambda (1/s) of the proposed scheme")
    ap.add_argument("--baseline-reach-s", type=float, default=6.0,
                    help="nominal time for the constant-speed MI schemes to reach the target")
    return ap


def baseline_params(args: argparse.Namespace) -> SchemeParams:
    """Scheme parameters of the constant-speed baselines from --baseline-reach-s."""
    if args.baseline_reach_s <= 0:
        raise SystemExit(f"--baseline-reach-s must be > 0, got {args.baseline_reach_s}")
    return SchemeParams(interval_s=args.baseline_reach_s)


def decoders_from_args(args: argparse.Namespace) -> Decoders:
    """Default decoders (Tables 2.5, 2.6, 3.1) with any measured metrics files applied."""
    if args.trials < 1:
        raise SystemExit(f"--trials must be >= 1, got {args.trials}")
    defaults = Decoders()
    models = {
        name: load_measured(path, getattr(defaults, name))
        if (path := getattr(args, f"{name}_metrics")) is not None
        else getattr(defaults, name)
        for name in DECODER_NAMES
    }
    return Decoders(**models)


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    """Write rows atomically (temp file then os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


def write_json(path: Path, payload: dict) -> None:
    """Atomic JSON write (run settings: seed, trials, decoders)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(payload, fh, indent=2, default=str)
    os.replace(tmp, path)


def run_record(args: argparse.Namespace, decoders: Decoders, **extra) -> dict:
    """Everything needed to rerun a table: arguments (seed included) and decoder models."""
    models = {name: asdict(getattr(decoders, name)) for name in DECODER_NAMES}
    return {"args": vars(args), "decoders": models, **extra}


def summary_row(label: str, s: Summary, reference: dict[str, float] | None = None) -> dict:
    """One CSV/Markdown row: measured metrics with CI and the thesis' values beside them."""
    row = {
        "case": label,
        "links": s.n_links,
        "SR_pct": round(s.sr_pct, 1),
        "SR_ci": round(s.sr_ci_pct, 1),
        "trial_SR_pct": round(s.trial_sr_pct, 1),
        "Mp_pct": round(s.mp_pct, 2),
        "Mp_ci": round(s.mp_ci_pct, 2),
        "SSE_pct": round(s.sse_pct, 2),
        "SSE_ci": round(s.sse_ci_pct, 2),
        "Ts_s": round(s.ts_s, 2),
        "Ts_ci": round(s.ts_ci_s, 2),
        "settled_pct": round(s.settled_pct, 1),
        "wrong_link_pct": round(s.wrong_link_pct, 1),
        "wrong_dir_pct": round(s.wrong_dir_pct, 1),
    }
    for key, value in (reference or {}).items():
        row[f"thesis_{key}"] = value
    return row


def markdown(rows: Sequence[dict]) -> str:
    """Markdown table: measured 'x +- ci' columns, then the thesis reference columns."""
    pairs = [
        ("SR_pct", "SR_ci", "SR %"),
        ("Mp_pct", "Mp_ci", "Mp %"),
        ("SSE_pct", "SSE_ci", "SSE %"),
        ("Ts_s", "Ts_ci", "Ts s"),
    ]
    refs = [k for k in rows[0] if k.startswith("thesis_")]
    head = [
        "case",
        *[p[2] for p in pairs],
        "trial SR %",
        "settled %",
        "wrong link %",
        "wrong MI %",
        *[r.replace("thesis_", "thesis ") for r in refs],
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            str(r["case"]),
            *[f"{r[m]} ± {r[c]}" for m, c, _ in pairs],
            str(r["trial_SR_pct"]),
            str(r["settled_pct"]),
            str(r["wrong_link_pct"]),
            str(r["wrong_dir_pct"]),
            *[str(r[k]) for k in refs],
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_episodes(path: Path, episodes: Sequence[Episode], title: str) -> None:
    """Position traces (event times marked) and velocity references of a few link movements."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ep in episodes:
        label = f"link {ep.link} ({LINK_LED_HZ[ep.link]:g} Hz LED), target {ep.target_rad:+.2f} rad"
        (line,) = axes[0].plot(ep.t_s, ep.position_rad / ep.target_rad, label=label)
        for t_ev in ep.events_s:
            i = min(int(np.searchsorted(ep.t_s, t_ev)), ep.t_s.size - 1)
            axes[0].plot(t_ev, ep.position_rad[i] / ep.target_rad, "v", color=line.get_color())
        axes[1].plot(ep.t_s, ep.velocity_ref_rad_s, color=line.get_color())
    axes[0].axhspan(0.98, 1.02, color="grey", alpha=0.3, label="2% band")
    axes[0].set_ylabel("position / target")
    axes[0].legend(loc="lower right")
    axes[1].set_ylabel("velocity reference (rad/s)")
    axes[1].set_xlabel("time (s)")
    axes[0].set_title(f"{title} (markers: decoded P300/ErrP events)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_scheme_table(
    args: argparse.Namespace,
    decoders: Decoders,
    cases: Sequence[tuple[str, str, SchemeParams, dict[str, float]]],
    table: str,
) -> list[dict]:
    """Simulate each (label, scheme, params, thesis reference) case; write CSV, plots, run.json."""
    rows = []
    for i, (label, scheme, params, ref) in enumerate(cases):
        summary, trials = run_monte_carlo(
            scheme, params, args.trials, seed=args.seed + 1000 * i, decoders=decoders
        )
        rows.append(summary_row(label, summary, ref))
        plot_episodes(args.out / f"traces_{scheme}.png", trials[0], label)
    write_csv(args.out / f"{table}.csv", rows)
    write_json(args.out / "run.json", run_record(args, decoders, cases=[c[:3] for c in cases]))
    print(f"## {table} (simulated, {args.trials} trials x 3 links per row, seed {args.seed})\n")
    print(markdown(rows))
    return rows
