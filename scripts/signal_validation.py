"""Statistical validation of the recorded signals (thesis 2.6, Tables 2.6-2.9, Figs. 2.21-2.23).

    python scripts/signal_validation.py                         # synthetic, subjects 1-10
    python scripts/signal_validation.py --subjects 1 2 3 --out outputs/signals

The tests and figures are those of ``eegnets.thesis_tables.signal_validation``. Prints
Markdown beside the thesis' values; writes the CSV tables, tables_2_7_2_8.md, the figures
and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from eegnets.thesis_tables.signal_validation import DEFAULT_OUT, signal_validation


def main() -> None:
    ap = script_parser(__doc__, DEFAULT_OUT, seed=None)
    ap.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)))
    args = ap.parse_args()
    write_outputs(args.out, signal_validation(args.subjects, args.out), args)


if __name__ == "__main__":
    main()
