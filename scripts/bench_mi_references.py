"""Benchmark: the thesis' CSP + CNN against the public reference MI decoders, same folds.

    python scripts/bench_mi_references.py                             # synthetic MI, 10 x 5
    python scripts/bench_mi_references.py --subjects 1 2 3 --runs 2
    python scripts/bench_mi_references.py --data physionet_mi --root /data/eegmmidb \\
        --subjects 1 2 3 4 5 --runs 6
    python scripts/bench_mi_references.py --protocol loso --runs 1    # across subjects
    python scripts/bench_mi_references.py --data synthetic_mi_small --protocol kfold \\
        --tmin 0.5 --tmax 2.5 --variant EA=model.align=euclidean \\
        --align-references euclidean                                   # small data, 0.5-2.5 s

The comparison is ``eegnets.thesis_tables.mi_references``: CSP + LDA and pyRiemann's tangent
space always, braindecode's ShallowFBCSPNet where installed (``pip install -e
'.[reference]'``). Each ``--variant NAME=KEY=VALUE[,KEY=VALUE]`` adds a CSP + CNN row with
those overrides on the same folds, compared with the plain recipe; ``--align-references
euclidean riemann`` adds both reference pipelines on session-aligned epochs. Ends with one
machine-readable line per reference, ``diff <reference>: <mean> pp`` (``best reference``: the
highest mean CA).
A benchmark, not a test: it asserts nothing. Writes rows.csv, table.md, differences.csv,
variants.csv and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from eegnets.splits import PROTOCOLS
from eegnets.thesis_tables.mi_references import ALIGN_LABELS, DEFAULT_OUT, mi_references


def main() -> None:
    ap = script_parser(__doc__, DEFAULT_OUT)
    ap.add_argument("--data", default="synthetic_mi", help="an MI data description")
    ap.add_argument("--root", help="data.root of a real dataset")
    ap.add_argument("--experiment", default="mi_csp_cnn", help="the train.py decoder")
    ap.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--protocol", choices=PROTOCOLS, help="default: the data description's")
    ap.add_argument("--tmin", type=float, help="window start after the cue, s (default: the "
                    "paradigm's data.paradigm.tmin_s)")
    ap.add_argument("--tmax", type=float, help="window end after the cue, s (default: the "
                    "paradigm's data.paradigm.tmax_s)")
    ap.add_argument("--variant", nargs="*", default=[], help="NAME=KEY=VALUE[,KEY=VALUE]: a "
                    "CSP + CNN row with these overrides, e.g. EA=model.align=euclidean")
    ap.add_argument("--align-references", nargs="*", default=[],
                    choices=list(ALIGN_LABELS), help="also run CSP + LDA and the "
                    "tangent space on epochs aligned per session by these model.align methods")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    args = ap.parse_args()
    write_outputs(args.out, mi_references(args), args)


if __name__ == "__main__":
    main()
