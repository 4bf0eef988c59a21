"""Table 2.15: only MI (on-off), MI+ErrP with a fixed offset turn, and the proposed scheme.

Usage: python scripts/control_table_2_15.py [--trials 150] [--seed 0] [--decay 1.5] [--out DIR]
"""

from __future__ import annotations

from system.control.reporting import (
    baseline_params,
    decoders_from_args,
    run_scheme_table,
    scheme_parser,
)
from system.control.simulation import SchemeParams

KEYS = ("SSE_pct", "Mp_pct", "Ts_s", "SR_pct")
THESIS = {  # Table 2.15 of the thesis
    "Only MI": (7.73, 5.4, 35, 48.3),
    "MI+ErrP": (2.1, 4.9, 31, 85.6),
    "Proposed (n=3, T=2)": (0.12, 3.2, 9.89, 92.1),
}


def main() -> None:
    args = scheme_parser(__doc__, "outputs/control/table_2_15").parse_args()
    baseline = baseline_params(args)
    cases = [
        ("Only MI", "mi_only", baseline),
        ("MI+ErrP", "mi_errp", baseline),
        ("Proposed (n=3, T=2)", "proposed", SchemeParams(3, 2.0, args.decay)),
    ]
    refs = [dict(zip(KEYS, THESIS[label], strict=True)) for label, _, _ in cases]
    run_scheme_table(
        args,
        decoders_from_args(args),
        [(*c, r) for c, r in zip(cases, refs, strict=True)],
        "table_2_15",
    )


if __name__ == "__main__":
    main()
