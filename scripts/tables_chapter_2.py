"""Thesis chapter 2's decoder tables (2.4, 2.5, 2.10-2.13) from real runs, beside the thesis.

    python scripts/tables_chapter_2.py                              # synthetic, 10 x 5 runs
    python scripts/tables_chapter_2.py --subjects 1 2 3 --runs 2    # quicker
    python scripts/tables_chapter_2.py --signals MI --data MI=physionet_mi \\
        --override data.root=/data/eegmmidb "data.paradigm.classes=[left,right,rest]" ...

The decoders and rows are those of ``eegnets.thesis_tables.chapter_2``. Writes rows.csv,
table_2_4.csv, table_2_5_<signal>.csv, tables_chapter_2.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import write_outputs
from eegnets.tables import table_parser
from eegnets.thesis_tables.chapter_2 import DATA, DEFAULT_OUT, chapter_2_tables


def main() -> None:
    args = table_parser(__doc__, list(DATA), DEFAULT_OUT).parse_args()
    write_outputs(args.out, chapter_2_tables(args), args)


if __name__ == "__main__":
    main()
