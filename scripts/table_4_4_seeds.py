"""Table 4.4 over seeds: runs of scripts/table_4_4.py that differ only in --seed, compared.

    python scripts/table_4_4_seeds.py outputs/t44/seed0 outputs/t44/seed1 outputs/t44/seed2 \
        --out outputs/table_4_4_seeds

Each RUN is a folder written by ``table_4_4.py``. The runs must differ only in their seed
(else the script stops and names the field and the folders; what must agree:
:mod:`oognet.evaluation.seeds`). Per row of the table: mean, sample sd and range over the
seeds; OOGNet minus the best combined baseline of the same run, with its 95 % t interval; with
``true_boxes/`` probes (``scripts/grasps_on_true_boxes.py``), the share grasped correctly per
seed and predictor and OOGNet's paired lead. ``--rows KEY ...`` compares only those rows.

Writes into ``--out``: ``table_4_4_seeds.md``, ``table_4_4_seeds.csv`` (one line per row),
``table_4_4_seeds.png`` (mAPg per seed and row), with probed runs
``table_4_4_seeds_true_boxes.csv`` and ``.png``, and ``run.json`` (arguments, code version).
"""

from __future__ import annotations

from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs
from bcirun.files import atomic_write
from oognet.evaluation.seeds import compare_seeds
from oognet.evaluation.seeds_report import mapg_figure, markdown, true_boxes_figure

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> None:
    parser = script_parser(__doc__, ROOT / "outputs" / "table_4_4_seeds", seed=None)
    parser.add_argument("runs", nargs="+", help="output folders of scripts/table_4_4.py")
    parser.add_argument("--rows", nargs="+", metavar="KEY",
                        help="compare only these rows (table_4_4.csv 'key'), e.g. oognet")
    args = parser.parse_args(argv)
    comparison = compare_seeds(args.runs, args.rows)
    text = markdown(comparison)
    tables = {"table_4_4_seeds.csv": comparison.lines}
    figure = mapg_figure(comparison.runs)
    atomic_write(args.out / "table_4_4_seeds.png", lambda p: figure.savefig(p, dpi=120))
    if comparison.probed:
        tables["table_4_4_seeds_true_boxes.csv"] = comparison.true_box_lines
        probe = true_boxes_figure(comparison)
        atomic_write(args.out / "table_4_4_seeds_true_boxes.png",
                     lambda p: probe.savefig(p, dpi=120))
    write_outputs(args.out, RunOutputs(tables, {"table_4_4_seeds.md": text}, text), args)


if __name__ == "__main__":
    main()
