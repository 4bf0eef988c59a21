"""Evaluate grasp predictions on a dataset: mAPg (4.7.3), detection mAP, top-1 grasp success.

    python scripts/eval_grasps.py --dataset data/grasp_sim --predictions preds.json \
        [--split test --seed 0] [--figure preds.png] [--out outputs/eval_grasps]

``--split test`` evaluates the test part of the datamodule's 4:1 split for ``--seed``;
``--split all`` every image. ``--figure`` draws predictions over a few images (Figs. 4.19-4.28).
Writes into ``--out``: ``eval_grasps.csv`` (APg per class, then all classes),
``eval_grasps.md`` (APg per class and the summary) and ``run.json``.
"""

from __future__ import annotations

from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs
from bcirun.files import atomic_write
from oognet.data.dataset import GraspDataset
from oognet.data.visualize import save_figure
from oognet.evaluation.predictions_file import (
    evaluate_file,
    markdown,
    prediction_panels,
    report_lines,
    result_rows,
)

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = script_parser(__doc__, ROOT / "outputs" / "eval_grasps")  # --seed: the split's
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--predictions", required=True)
    ap.add_argument("--split", choices=["test", "all"], default="test")
    ap.add_argument("--figure", help="PNG of predictions over the first few evaluated images")
    ap.add_argument("--figure-images", type=int, default=4)
    args = ap.parse_args()
    ds = GraspDataset(args.dataset)
    result = evaluate_file(ds, args.predictions, args.split, args.seed)
    report = "\n".join(report_lines(result, ds.categories))
    print(report)
    if args.figure:
        panels = prediction_panels(ds, result, args.figure_images)
        atomic_write(args.figure, lambda p: save_figure(panels, str(p)))
        print(f"figure: {args.figure}")
    write_outputs(args.out, RunOutputs({"eval_grasps.csv": result_rows(result, ds.categories)},
                                       {"eval_grasps.md": markdown(result, ds.categories)}),
                  args)


if __name__ == "__main__":
    main()
