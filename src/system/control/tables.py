"""The thesis' controller tables from simulated 3-link trials, beside the thesis' values:
Table 2.14 (the proposed P300 scheme, Algorithm 1, over n x T), Table 2.15 (only MI, MI+ErrP
and the proposed scheme) and Table 3.5 (the chapter-2 schemes and the fuzzy scheme).

Each function takes the options of :func:`system.control.reporting.base_parser` and returns
:class:`bcirun.cli.RunOutputs`; the traces and figures are written into ``args.out``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bcirun.cli import RunOutputs  # noqa: E402
from system.control.decoders import DecoderModel  # noqa: E402
from system.control.fuzzy import MamdaniController, sugeno_displacement  # noqa: E402
from system.control.reporting import (  # noqa: E402
    baseline_params,
    control_record,
    decay_ratios,
    decoders_from_args,
    markdown,
    plot_episodes,
    proposed_params,
    summary_row,
    task_config_from_args,
)
from system.control.simulation import Decoders, SchemeParams, run_monte_carlo  # noqa: E402
from system.control.stability import DECAY_GRID  # noqa: E402

# Table 2.14 of the thesis: (n, T) -> SR %, Mp %, SSE %, Ts s
THESIS_2_14 = {
    (1, 1): (86.5, 4.3, 0.32, 4.12),
    (3, 1): (90.2, 4.1, 0.18, 6.66),
    (5, 1): (90.4, 4.1, 0.10, 8.10),
    (1, 2): (89.9, 3.1, 0.20, 5.16),
    (3, 2): (92.1, 3.2, 0.12, 9.89),
    (5, 2): (92.5, 3.1, 0.09, 14.75),
    (1, 3): (91.5, 2.9, 0.15, 6.9),
    (3, 3): (92.6, 3.0, 0.12, 13.08),
    (5, 3): (92.8, 2.8, 0.08, 20.30),
}
KEYS_2_15 = ("SSE_pct", "Mp_pct", "Ts_s", "SR_pct")
THESIS_2_15 = {
    "Only MI": (7.73, 5.4, 35, 48.3),
    "MI+ErrP": (2.1, 4.9, 31, 85.6),
    "Proposed (n=3, T=2)": (0.12, 3.2, 9.89, 92.1),
}
KEYS_3_5 = ("SR_pct", "SSE_pct", "Mp_pct", "Ts_s")
THESIS_3_5 = {
    "MI": (76.2, 6.22, 6.2, 18),
    "MI+SSVEP": (88.5, 6.09, 5.9, 15),
    "MI+P300": (84.3, 3.21, 4.5, 13),
    "MI+ErrP": (85.8, 2.1, 4.9, 16),
    "MI+P300+SSVEP (chapter 2)": (90.2, 0.31, 4.2, 20),
    "Fuzzy (proposed, chapter 3)": (92.1, 0.15, 4.1, 6),
}
Case = tuple[str, str, SchemeParams, dict[str, float]]


def plot_lambda_rule(path: Path, args: argparse.Namespace, p300: DecoderModel) -> None:
    """K/Ts over lambda for each (n, T) with the chosen lambda marked (Fig. 2.9 slices)."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=False)
    for ax, t in zip(axes, (1, 2, 3), strict=True):
        for n in (1, 3, 5):
            lam, ratios = decay_ratios(args.lambda_rule, n, float(t), args.v0, args.reversal, p300)
            (line,) = ax.plot(DECAY_GRID, ratios, label=f"n={n}: lambda*={lam:g}")
            ax.plot(lam, ratios[list(DECAY_GRID).index(lam)], "o", color=line.get_color())
        ax.set_title(f"T = {t} s, rule '{args.lambda_rule}'")
        ax.set_xlabel("lambda (1/s)")
        ax.set_ylabel("K/Ts (1/s)")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fuzzy(path: Path) -> None:
    """Membership functions of error and displacement and the input-output map (spacings)."""
    c = MamdaniController()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for name, mf in c.error_sets.items():
        (line,) = axes[0].plot(c.universe, mf(c.universe), label=f"{name} (error)")
        axes[0].plot(
            c.universe, c.output_sets[name](c.universe), "--", color=line.get_color(), lw=1
        )
    for x in range(-int(c.limit), int(c.limit) + 1):
        axes[0].axvline(x, color="grey", lw=0.4)
    axes[0].set_xlabel("landmark spacings; solid: error sets, dashed: displacement sets")
    axes[0].set_ylabel("membership")
    axes[0].set_title("Figs. 3.3-3.4 (grey: landmark LEDs)")
    axes[0].legend(fontsize=8)
    e = np.linspace(-c.limit, c.limit, 241)
    axes[1].plot(e, [c.displacement(x) for x in e], label="Mamdani (min-max, CoG)")
    axes[1].plot(e, [sugeno_displacement(c, x) for x in e], "--", label="Takagi-Sugeno (5.2)")
    axes[1].plot(e, e, ":", color="k", label="identity")
    axes[1].set_xlabel("error read on the landmarks (spacings)")
    axes[1].set_ylabel("angular displacement (spacings)")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table_2_14(args: argparse.Namespace) -> RunOutputs:
    """Table 2.14: the proposed scheme in every (n, T) cell, lambda from ``--decay`` or the
    ``--lambda-rule`` optimum; writes one trial's traces per cell and, without ``--decay``,
    the K/Ts curves with each lambda* marked (``lambda_rule.png``).

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`system.control.reporting.base_parser`.

    Returns
    -------
    RunOutputs
        ``table_2_14.csv`` and ``table_2_14.md`` (printed), the run record's task, decoders
        and lambda* per cell.
    """
    decoders, cfg = decoders_from_args(args), task_config_from_args(args)
    rows, lambdas = [], {}
    for (n, interval_s), ref in THESIS_2_14.items():
        params = proposed_params(args, n, float(interval_s), decoders.p300)
        lambdas[f"n={n},T={interval_s}"] = params.decay_per_s
        summary, trials = run_monte_carlo(
            "proposed", params, args.trials, args.seed + 100 * n + interval_s, decoders, cfg
        )
        keys = ("SR_pct", "Mp_pct", "SSE_pct", "Ts_s")
        row = summary_row(f"n={n}, T={interval_s}", summary, dict(zip(keys, ref, strict=True)))
        row["lambda"] = params.decay_per_s
        rows.append(row)
        plot_episodes(
            args.out / f"traces_n{n}_T{interval_s}.png",
            trials[0],
            f"Proposed n={n}, T={interval_s} s, lambda={params.decay_per_s:g}, {args.reversal}",
        )
    if args.decay is None:
        plot_lambda_rule(args.out / "lambda_rule.png", args, decoders.p300)
    text = (
        f"## Table 2.14 (simulated, {args.trials} trials x 3 links per cell, seed {args.seed}, "
        f"reversal {args.reversal}, lambda {args.decay or 'rule ' + args.lambda_rule})\n\n"
        + markdown(rows)
    )
    return RunOutputs(tables={"table_2_14.csv": rows}, texts={"table_2_14.md": text + "\n"},
                      printed=text, record=control_record(decoders, cfg, lambda_star=lambdas))


def scheme_table(args: argparse.Namespace, decoders: Decoders, cases: Sequence[Case],
                 table: str) -> RunOutputs:
    """Simulate each (label, scheme, params, thesis reference) case and write one trial's
    traces per case (``traces_<scheme>.png``).

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`system.control.reporting.scheme_parser`.
    decoders : Decoders
        The decoder models of the simulation.
    cases : sequence of (str, str, SchemeParams, dict)
        Row label, scheme name, its parameters and the thesis' values by column.
    table : str
        The table's file stem (``table_2_15``).

    Returns
    -------
    RunOutputs
        ``<table>.csv`` and ``<table>.md`` (printed) and the run record's entries.
    """
    cfg = task_config_from_args(args)
    rows = []
    for i, (label, scheme, params, ref) in enumerate(cases):
        summary, trials = run_monte_carlo(
            scheme, params, args.trials, seed=args.seed + 1000 * i, decoders=decoders, cfg=cfg
        )
        row = summary_row(label, summary, ref)
        if scheme == "proposed":
            row["lambda"] = params.decay_per_s
        rows.append(row)
        plot_episodes(args.out / f"traces_{scheme}.png", trials[0], label)
    text = (f"## {table} (simulated, {args.trials} trials x 3 links per row, seed {args.seed})"
            f"\n\n{markdown(rows)}")
    return RunOutputs(tables={f"{table}.csv": rows}, texts={f"{table}.md": text + "\n"},
                      printed=text,
                      record=control_record(decoders, cfg, cases=[c[:3] for c in cases]))


def _cases(labels: Sequence[tuple[str, str]], thesis: dict[str, tuple], keys: Sequence[str],
           args: argparse.Namespace, decoders: Decoders) -> list[Case]:
    """(label, scheme) pairs with their parameters (the proposed scheme at n=3, T=2) and
    the thesis' values."""
    baseline = baseline_params(args)
    return [(label, scheme,
             proposed_params(args, 3, 2.0, decoders.p300) if scheme == "proposed" else baseline,
             dict(zip(keys, thesis[label], strict=True))) for label, scheme in labels]


def table_2_15(args: argparse.Namespace) -> RunOutputs:
    """Table 2.15: only MI (on-off), MI+ErrP with a fixed offset turn, and the proposed scheme
    (Table 2.14's cell n=3, T=2); see :func:`scheme_table`."""
    decoders = decoders_from_args(args)
    labels = [("Only MI", "mi_only"), ("MI+ErrP", "mi_errp"),
              ("Proposed (n=3, T=2)", "proposed")]
    return scheme_table(args, decoders, _cases(labels, THESIS_2_15, KEYS_2_15, args, decoders),
                        "table_2_15")


def table_3_5(args: argparse.Namespace) -> RunOutputs:
    """Table 3.5: MI, MI+SSVEP, MI+P300, MI+ErrP, MI+P300+SSVEP (chapter 2, Table 2.14's cell
    n=3, T=2) and the fuzzy scheme; also writes the fuzzy membership functions (Figs.
    3.3-3.4) and the controller's input-output map (``fuzzy_membership.png``)."""
    decoders = decoders_from_args(args)
    labels = [("MI", "mi_only"), ("MI+SSVEP", "mi_ssvep"), ("MI+P300", "mi_p300"),
              ("MI+ErrP", "mi_errp"), ("MI+P300+SSVEP (chapter 2)", "proposed"),
              ("Fuzzy (proposed, chapter 3)", "fuzzy")]
    outputs = scheme_table(args, decoders, _cases(labels, THESIS_3_5, KEYS_3_5, args, decoders),
                           "table_3_5")
    plot_fuzzy(args.out / "fuzzy_membership.png")
    return outputs
