"""Grasps on the true boxes of a Table 4.4 run's held-out images: each model's grasps with
detection taken out.

    python scripts/grasps_on_true_boxes.py --run outputs/table_4_4/RUN \
        [--checkpoint-dir CKPT] [--root data/grasp_sim] [--out DIR]

``--run`` is a ``scripts/table_4_4.py`` output folder; ``--root`` and ``--checkpoint-dir``
replace the dataset and checkpoint folder it recorded. Predictors and their rows:
:mod:`oognet.evaluation.true_boxes`. Printed and written into ``--out`` (default
``RUN/true_boxes``): ``grasps_on_true_boxes.csv`` and ``.md`` (outcome shares under the
rectangle metric, eq. 4.18; OOGNet's grasp loss per part, eq. 4.9), the same per class
(``grasps_on_true_boxes_per_class.csv``, ``.md`` and ``.png``, with each class's share of
ambiguous training targets) and ``run.json`` (arguments, code version, what was read, the
source run's settings).
"""

from __future__ import annotations

import time
from pathlib import Path

import torch

from bcirun.cli import RunOutputs, script_parser, write_outputs
from bcirun.files import atomic_write
from oognet.evaluation.true_boxes import probe_run
from oognet.evaluation.true_boxes_report import markdown, per_class_figure, per_class_markdown


def main(argv: list[str] | None = None) -> None:
    ap = script_parser(__doc__, "RUN/true_boxes", seed=None)
    ap.set_defaults(out=None)  # RUN/true_boxes of the --run given
    ap.add_argument("--run", type=Path, required=True, help="a scripts/table_4_4.py output folder")
    ap.add_argument("--checkpoint-dir", type=Path, help="default: the run's checkpoint_dir")
    ap.add_argument("--root", type=Path, help="dataset folder; default: the run's dataset")
    ap.add_argument("--num-threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.num_threads)
    start = time.perf_counter()
    probe = probe_run(args.run, args.root, args.checkpoint_dir)
    out = args.out or args.run / "true_boxes"
    table = markdown(probe.rows, probe.n_test_images)
    class_table = per_class_markdown(probe.class_rows)
    figure = per_class_figure(probe.class_rows)
    atomic_write(out / "grasps_on_true_boxes_per_class.png",
                 lambda path: figure.savefig(path, dpi=120, format="png"))
    record = {"dataset": probe.dataset, "oognet_checkpoint": probe.oognet_checkpoint,
              "grconvnet_checkpoint": probe.grconvnet_checkpoint,
              "n_test_images": probe.n_test_images, "n_train_images": probe.n_train_images,
              "seconds": round(time.perf_counter() - start, 1), "source_run": probe.source_run}
    write_outputs(out, RunOutputs(
        {"grasps_on_true_boxes.csv": probe.rows,
         "grasps_on_true_boxes_per_class.csv": probe.class_rows},
        {"grasps_on_true_boxes.md": table, "grasps_on_true_boxes_per_class.md": class_table},
        f"{table}\n{class_table}", record), args)


if __name__ == "__main__":
    main()
