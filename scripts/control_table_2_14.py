"""Table 2.14: proposed P300 scheme (Algorithm 1) over n x T, from simulated 3-link trials.

lambda for each (n, T) maximises K/Ts (section 2.3.3, Fig. 2.9), as the thesis prescribes.
Usage: python scripts/control_table_2_14.py [--trials 150] [--seed 0] [--out DIR]
"""

from __future__ import annotations

import numpy as np

from system.control.reporting import (
    base_parser,
    decoders_from_args,
    markdown,
    plot_episodes,
    run_record,
    summary_row,
    write_csv,
    write_json,
)
from system.control.simulation import SchemeParams, run_monte_carlo
from system.control.stability import best_decay

# Table 2.14 of the thesis: (n, T) -> SR %, Mp %, SSE %, Ts s
THESIS = {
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
DECAY_GRID = np.round(np.linspace(0.1, 3.0, 12), 3)


def main() -> None:
    ap = base_parser(__doc__, "outputs/control/table_2_14", default_trials=150)
    ap.add_argument(
        "--decay",
        type=float,
        default=None,
        help="use this lambda (1/s) in every cell instead of the K/Ts optimum",
    )
    args = ap.parse_args()
    if args.decay is not None and args.decay < 0:
        raise SystemExit(f"--decay must be >= 0, got {args.decay}")
    decoders = decoders_from_args(args)
    rows, lambdas = [], {}
    for (n, interval_s), ref in THESIS.items():
        lam = args.decay if args.decay is not None else best_decay(n, interval_s, DECAY_GRID)[0]
        lambdas[f"n={n},T={interval_s}"] = lam
        summary, trials = run_monte_carlo(
            "proposed",
            SchemeParams(n, float(interval_s), lam),
            args.trials,
            seed=args.seed + 100 * n + interval_s,
            decoders=decoders,
        )
        keys = ("SR_pct", "Mp_pct", "SSE_pct", "Ts_s")
        row = summary_row(f"n={n}, T={interval_s}", summary, dict(zip(keys, ref, strict=True)))
        row["lambda"] = lam
        rows.append(row)
        plot_episodes(
            args.out / f"traces_n{n}_T{interval_s}.png",
            trials[0],
            f"Proposed scheme n={n}, T={interval_s} s, lambda={lam}",
        )
    write_csv(args.out / "table_2_14.csv", rows)
    write_json(args.out / "run.json", run_record(args, decoders, lambda_star=lambdas))
    print(f"## Table 2.14 (simulated, {args.trials} trials x 3 links per cell, seed {args.seed})\n")
    print(markdown(rows))
    print("\nlambda* (max K/Ts):", lambdas)


if __name__ == "__main__":
    main()
