"""Table 3.5: MI, MI+SSVEP, MI+P300, MI+ErrP, MI+P300+SSVEP (chapter 2) and the fuzzy scheme.

    python scripts/control_table_3_5.py [--trials 150] [--seed 0] [--reversal continuous]
        [--anticipate-stop] [--landmarks absolute] [--baseline-reach-s 6] [--out DIR]

The chapter-2 row is Table 2.14's cell n=3, T=2 (same lambda rule, or --decay;
``system.control.tables.table_3_5``). Writes table_3_5.csv, table_3_5.md, run.json, one
trial's traces per scheme, and the fuzzy membership functions (Figs. 3.3-3.4) with the
controller's input-output map (fuzzy_membership.png) into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from system.control.reporting import scheme_parser
from system.control.tables import table_3_5


def main() -> None:
    args = scheme_parser(__doc__, "outputs/control/table_3_5").parse_args()
    write_outputs(args.out, table_3_5(args), args)


if __name__ == "__main__":
    main()
