"""Tables 4.6-4.8 (thesis 4.7.4): the online BCI with simulated subjects, beside the thesis.

    python train.py experiment=mi_online hydra.run.dir=outputs/online_decoders/mi
    python train.py experiment=p300_online hydra.run.dir=outputs/online_decoders/p300
    python scripts/online_tables.py [--subjects 1 2 ...] [--trials 12] [--methods ...]
        [--detector maskrcnn.pt] [--oognet oognet.pt] [--out DIR]
    python scripts/online_tables.py --from-logs DIR   # recompute from a run's logs/

Runs the proposed system and the two manual-trajectory baselines, writes one event log per
trial into --out/logs/<method>/, and computes the tables from those logs
(``system.online.experiment``): table_4_6.csv, table_4_7.csv, table_4_8.csv, failures.csv,
tables_4_6_to_4_8.md and run.json.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.online.experiment import add_arguments, online_tables


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/online/tables")).parse_args()
    write_outputs(args.out, online_tables(args), args)


if __name__ == "__main__":
    main()
