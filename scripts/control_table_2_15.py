"""Table 2.15: only MI (on-off), MI+ErrP with a fixed offset turn, and the proposed scheme.

    python scripts/control_table_2_15.py [--trials 150] [--seed 0] [--reversal continuous]
        [--anticipate-stop] [--baseline-reach-s 6] [--out DIR]

The proposed row is Table 2.14's cell n=3, T=2 (same lambda rule, or --decay;
``system.control.tables.table_2_15``). Writes table_2_15.csv, table_2_15.md, run.json and
one trial's traces per scheme into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from system.control.reporting import scheme_parser
from system.control.tables import table_2_15


def main() -> None:
    args = scheme_parser(__doc__, "outputs/control/table_2_15").parse_args()
    write_outputs(args.out, table_2_15(args), args)


if __name__ == "__main__":
    main()
