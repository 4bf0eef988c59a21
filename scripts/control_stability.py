"""Stability study of section 2.3.3 (root contours, gain ranges, K/Ts) and chapter 5's laws.

    python scripts/control_stability.py [--out outputs/control/stability] [--v0 2.5]
        [--lambda-rule loop|dc]

The figures and tables are those of ``system.control.stability_study``: root contours (Figs.
2.8, 2.10-2.18), the K/Ts surface (Fig. 2.9), the inner-loop step response (Fig. 2.7), the
velocity profile and the chapter-5 phase plane. Deterministic: there is no seed. Writes
readings.csv, gain_ranges.csv, best_lambda.csv, nonlinear.csv, stability.md, the figures and
run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.control.stability import K_READINGS
from system.control.stability_study import stability_study


def main() -> None:
    ap = script_parser(__doc__, "outputs/control/stability", seed=None)
    ap.add_argument("--v0", type=float, default=2.5, help="v0 of the K/Ts surface (K = 2 v0)")
    ap.add_argument("--lambda-rule", choices=K_READINGS, default="loop", help="what K means")
    args = ap.parse_args()
    write_outputs(args.out, stability_study(args.out, args.v0, args.lambda_rule), args)


if __name__ == "__main__":
    main()
