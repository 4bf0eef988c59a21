"""Benchmark: the thesis' CSP + CNN against the public reference MI decoders, same folds.

    python scripts/bench_mi_references.py                             # synthetic MI, 10 x 5
    python scripts/bench_mi_references.py --subjects 1 2 3 --runs 2
    python scripts/bench_mi_references.py --data physionet_mi --root /data/eegmmidb \\
        --subjects 1 2 3 4 5 --runs 6
    python scripts/bench_mi_references.py --protocol loso --runs 1    # across subjects

The comparison is ``eegnets.thesis_tables.mi_references``; it needs pyRiemann or braindecode
(``pip install -e '.[reference]'``). Ends with one machine-readable line per reference,
``diff <reference>: <mean> pp``. A benchmark, not a test: it asserts nothing. Writes
rows.csv, table.md, differences.csv and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from eegnets.splits import PROTOCOLS
from eegnets.thesis_tables.mi_references import DEFAULT_OUT, mi_references


def main() -> None:
    ap = script_parser(__doc__, DEFAULT_OUT)
    ap.add_argument("--data", default="synthetic_mi", help="an MI data description")
    ap.add_argument("--root", help="data.root of a real dataset")
    ap.add_argument("--experiment", default="mi_csp_cnn", help="the train.py decoder")
    ap.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--protocol", choices=PROTOCOLS, help="default: the data description's")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args()
    write_outputs(args.out, mi_references(args), args)


if __name__ == "__main__":
    main()
