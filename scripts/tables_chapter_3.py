"""Thesis chapter 3's detector tables (3.1, 3.2-3.4) from real runs, beside the thesis.

    python scripts/tables_chapter_3.py                              # synthetic, 10 x 5 runs
    python scripts/tables_chapter_3.py --subjects 1 2 --runs 2
    python scripts/tables_chapter_3.py --signals MI --data MI=physionet_mi \\
        --override data.root=/data/eegmmidb

The detectors and rows are those of ``eegnets.thesis_tables.chapter_3``. Writes rows.csv,
table_3_1.csv, table_3_2.csv to table_3_4.csv, tables_chapter_3.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from eegnets.tables import table_parser
from eegnets.thesis_tables.chapter_3 import DATA, DEFAULT_OUT, chapter_3_tables


def main() -> None:
    args = table_parser(__doc__, list(DATA), DEFAULT_OUT).parse_args()
    write_outputs(args.out, chapter_3_tables(args), args)


if __name__ == "__main__":
    main()
