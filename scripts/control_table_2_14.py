"""Table 2.14: the proposed P300 scheme (Algorithm 1) over n x T, from simulated 3-link trials.

    python scripts/control_table_2_14.py [--trials 150] [--seed 0] [--reversal continuous]
        [--lambda-rule loop] [--decay 1.5] [--out DIR]

lambda for each (n, T) maximises K/Ts (section 2.3.3, Fig. 2.9) as --lambda-rule says
(default "time": on the noise-free time-domain law; "loop"/"dc": on the Pade model), unless
--decay fixes it (``system.control.tables.table_2_14``). Writes table_2_14.csv,
table_2_14.md, run.json, the K/Ts curves with each lambda* marked (lambda_rule.png) and the
traces of one trial per cell into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from system.control.reporting import base_parser
from system.control.tables import table_2_14


def main() -> None:
    args = base_parser(__doc__, "outputs/control/table_2_14", default_trials=150).parse_args()
    write_outputs(args.out, table_2_14(args), args)


if __name__ == "__main__":
    main()
