"""Shared helpers of the controller tables: CLI options, decoder loading, result rows,
Markdown and trace plots."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bcirun.cli import script_parser  # noqa: E402
from bcirun.tables import markdown_table  # noqa: E402
from system.control.decoders import DecoderModel, load_confusion, load_measured  # noqa: E402
from system.control.simulation import (  # noqa: E402
    LINK_LED_HZ,
    REVERSALS,
    Decoders,
    Episode,
    SchemeParams,
    Summary,
    TaskConfig,
    nominal_k_over_ts,
)
from system.control.stability import DECAY_GRID, K_READINGS, best_decay  # noqa: E402

# lambda rules: the K/Ts optimum on the noise-free time-domain law ("time"), or on the Pade
# model of eq. 2.17 with K = 2 v0 ("loop") or K = G(0) ("dc"); docs/controllers.md
LAMBDA_RULES = ("time", *K_READINGS)

DECODER_NAMES = ("ssvep", "mi", "p300", "errp")
# how a confusion_matrix.csv of each decoder maps onto the task: the classes of a decision in
# task order (SSVEP: the file's order, 7/10/12 Hz = links 1-3, Table 2.2; MI: RHMI clockwise,
# LHMI counter-clockwise, Table 2.3), or the positive class of an event detector
CONFUSION_MAPPING: dict[str, dict[str, object]] = {
    "ssvep": {},
    "mi": {"classes": ("right", "left")},
    "p300": {"positive": "target"},
    "errp": {"positive": "error"},
}
ABSOLUTE_LANDMARKS = (0.02, 12)  # --landmarks absolute: 0.02 rad spacing, 12 LEDs a side


def base_parser(doc: str | None, default_out: str, default_trials: int
                ) -> argparse.ArgumentParser:
    """Options shared by the table scripts: :func:`bcirun.cli.script_parser`'s ``--out`` and
    ``--seed``, then trials, decoders, readings and lambda."""
    ap = script_parser(doc, default_out)
    ap.add_argument("--trials", type=int, default=default_trials, help="3-link trials per cell")
    for name in DECODER_NAMES:
        group = ap.add_mutually_exclusive_group()
        group.add_argument(
            f"--{name}-metrics",
            type=Path,
            default=None,
            help=f"metrics.csv (columns tpr, fpr[, ct_s]) of a trained {name} decoder",
        )
        group.add_argument(
            f"--{name}-confusion",
            type=Path,
            default=None,
            help=f"confusion_matrix.csv of a trained {name} decoder",
        )
    ap.add_argument(
        "--reversal",
        choices=REVERSALS,
        default="crossing",
        help="speed after a P300: restart at the crossing speed (Algorithm 1) or eq. 2.3's "
        "single decay from motion onset",
    )
    ap.add_argument(
        "--anticipate-stop",
        action="store_true",
        help="users start voluntary stops (MI release, STOP gaze) early by their mean lag",
    )
    ap.add_argument(
        "--landmarks",
        choices=("relative", "absolute"),
        default="relative",
        help="fuzzy landmark LEDs every 3%% of the displacement, or every 0.02 rad",
    )
    ap.add_argument(
        "--tolerance-span-rad",
        type=float,
        default=None,
        help="2%% band of this span (rad) instead of 2%% of the commanded displacement",
    )
    ap.add_argument(
        "--decay",
        type=float,
        default=None,
        help="lambda (1/s) of the proposed scheme; default: the --lambda-rule optimum",
    )
    ap.add_argument(
        "--lambda-rule",
        choices=LAMBDA_RULES,
        default="time",
        help="lambda maximising K/Ts (Fig. 2.9) of the noise-free time-domain law (time), or of "
        "the Pade model with K = 2 v0 (loop) or K = G(0) (dc)",
    )
    ap.add_argument("--v0", type=float, default=2.5, help="v0 of the Pade-model rules")
    return ap


def scheme_parser(doc: str | None, default_out: str) -> argparse.ArgumentParser:
    """``base_parser`` plus the constant-speed schemes' reach time (Tables 2.15, 3.5)."""
    ap = base_parser(doc, default_out, default_trials=150)
    ap.add_argument(
        "--baseline-reach-s",
        type=float,
        default=6.0,
        help="nominal time for the constant-speed MI schemes to reach the target",
    )
    return ap


def baseline_params(args: argparse.Namespace) -> SchemeParams:
    """Scheme parameters of the constant-speed baselines from --baseline-reach-s."""
    if args.baseline_reach_s <= 0:
        raise SystemExit(f"--baseline-reach-s must be > 0, got {args.baseline_reach_s}")
    return SchemeParams(interval_s=args.baseline_reach_s)


@functools.cache
def decay_ratios(
    rule: str, n: int, interval_s: float, v0: float, reversal: str, p300: DecoderModel
) -> tuple[float, np.ndarray]:
    """(lambda*, K/Ts over DECAY_GRID) of one lambda rule (LAMBDA_RULES) at (n, T).

    Where no lambda scores (no noise-free trace settles in the 2% band) lambda* is the largest.
    """
    if rule not in LAMBDA_RULES:
        raise ValueError(f"rule must be one of {LAMBDA_RULES}, got {rule!r}")
    if rule != "time":
        return best_decay(n, interval_s, DECAY_GRID, v0, rule)
    ratios = np.array(
        [nominal_k_over_ts(SchemeParams(n, interval_s, lam, reversal), p300) for lam in DECAY_GRID]
    )
    i = int(np.argmax(ratios)) if ratios.max() > 0 else len(DECAY_GRID) - 1
    return float(DECAY_GRID[i]), ratios


def proposed_params(
    args: argparse.Namespace, n: int, interval_s: float, p300: DecoderModel
) -> SchemeParams:
    """The proposed scheme at (n, T): lambda from --decay or the --lambda-rule optimum."""
    if args.decay is not None and args.decay < 0:
        raise SystemExit(f"--decay must be >= 0, got {args.decay}")
    if args.v0 <= 0:
        raise SystemExit(f"--v0 must be > 0, got {args.v0}")
    lam = (
        args.decay
        if args.decay is not None
        else decay_ratios(args.lambda_rule, n, interval_s, args.v0, args.reversal, p300)[0]
    )
    return SchemeParams(n, interval_s, lam, args.reversal)


def task_config_from_args(args: argparse.Namespace) -> TaskConfig:
    """TaskConfig with the readings chosen on the command line."""
    if args.tolerance_span_rad is not None and args.tolerance_span_rad <= 0:
        raise SystemExit(f"--tolerance-span-rad must be > 0, got {args.tolerance_span_rad}")
    landmarks = (
        {"landmark_spacing_relative": False}
        | dict(zip(("landmark_spacing", "landmarks_per_side"), ABSOLUTE_LANDMARKS, strict=True))
        if args.landmarks == "absolute"
        else {}
    )
    return TaskConfig(
        anticipate_stop=args.anticipate_stop,
        tolerance_span_rad=args.tolerance_span_rad,
        **landmarks,
    )


def decoders_from_args(args: argparse.Namespace) -> Decoders:
    """Default decoders (Tables 2.5, 2.6, 3.1) with measured metrics or confusion applied."""
    if args.trials < 1:
        raise SystemExit(f"--trials must be >= 1, got {args.trials}")
    defaults = Decoders()
    models = {}
    for name in DECODER_NAMES:
        model = getattr(defaults, name)
        if (path := getattr(args, f"{name}_metrics")) is not None:
            model = load_measured(path, model)
        elif (path := getattr(args, f"{name}_confusion")) is not None:
            model = load_confusion(path, model, **CONFUSION_MAPPING[name])
        models[name] = model
    return Decoders(**models)


def control_record(decoders: Decoders, cfg: TaskConfig, **extra) -> dict:
    """The run record's entries of a controller table beside the seed and arguments
    (:func:`bcirun.cli.run_record`): the task readings and every decoder model."""
    models = {name: asdict(getattr(decoders, name)) for name in DECODER_NAMES}
    return {"task": asdict(cfg), "decoders": models, **extra}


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
        "SSE_median_pct": round(s.sse_median_pct, 3),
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
    """Markdown table: each measured 'x ± ci' column with the thesis' value beside it."""
    pairs = [
        ("SR_pct", "SR_ci", "SR %"),
        ("Mp_pct", "Mp_ci", "Mp %"),
        ("SSE_pct", "SSE_ci", "SSE %"),
        ("Ts_s", "Ts_ci", "Ts s"),
    ]
    extra = [k for k in ("lambda",) if any(k in r for r in rows)]
    head = ["case", *extra]
    for _, _, title in pairs:
        head += [title, "thesis"]
    head += ["SSE median %", "trial SR %", "settled %", "wrong link %", "wrong MI %"]
    lines = []
    for r in rows:
        cells = [str(r["case"]), *[str(r.get(k, "")) for k in extra]]
        for m, c, _ in pairs:
            cells += [f"{r[m]} ± {r[c]}", str(r.get(f"thesis_{m}", ""))]
        keys = ("SSE_median_pct", "trial_SR_pct", "settled_pct", "wrong_link_pct")
        cells += [str(r[k]) for k in (*keys, "wrong_dir_pct")]
        lines.append(cells)
    return markdown_table(head, lines)


def plot_episodes(path: Path, episodes: Sequence[Episode], title: str) -> None:
    """Position traces, their error near the target (events marked) and velocity references."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    for ep in episodes:
        label = f"link {ep.link} ({LINK_LED_HZ[ep.link]:g} Hz LED), target {ep.target_rad:+.2f} rad"
        ratio = ep.position_rad / ep.target_rad
        (line,) = axes[0].plot(ep.t_s, ratio, label=label)
        axes[1].plot(ep.t_s, 100 * (ratio - 1), color=line.get_color())
        idx = np.minimum(np.searchsorted(ep.t_s, ep.events_s), ep.t_s.size - 1).astype(int)
        axes[0].plot(ep.t_s[idx], ratio[idx], "v", color=line.get_color())
        axes[1].plot(ep.t_s[idx], 100 * (ratio[idx] - 1), "v", color=line.get_color())
        axes[2].plot(ep.t_s, ep.velocity_ref_rad_s, color=line.get_color())
    axes[0].axhspan(0.98, 1.02, color="grey", alpha=0.3, label="2% band")
    axes[0].set_ylabel("position / target")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[1].axhspan(-2, 2, color="grey", alpha=0.3)
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].set_ylim(-15, 15)
    axes[1].set_ylabel("position - target\n(% of displacement)")
    axes[2].set_ylabel("velocity reference (rad/s)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title(f"{title}\n(markers: decoded P300/ErrP/stop events)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
