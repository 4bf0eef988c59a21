"""Thesis Table 4.1 (EEG classifiers compared) and Table 4.3 (Friedman tests) from real runs.

    python scripts/table_4_1.py                                  # synthetic, 10 subjects x 5
    python scripts/table_4_1.py --subjects 1 2 3 --runs 2        # quicker
    python scripts/table_4_1.py --protocol loso --runs 1         # leave one subject out
    python scripts/table_4_1.py --signals MI --data MI=physionet_mi \\
        --override data.root=/data/eegmmidb                      # a real MI dataset

The rows are those of ``eegnets.thesis_tables.table_4_1``. Writes rows.csv, table_4_1.csv,
table_4_1.md, table_4_3.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from eegnets.tables import table_parser
from eegnets.thesis_tables.table_4_1 import DATA, DEFAULT_OUT, table_4_1


def main() -> None:
    ap = table_parser(__doc__, list(DATA), DEFAULT_OUT)
    ap.add_argument("--rows", nargs="*", default=[], help="only these classifier names")
    args = ap.parse_args()
    write_outputs(args.out, table_4_1(args), args)


if __name__ == "__main__":
    main()
