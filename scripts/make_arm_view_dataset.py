"""Render detection frames from the simulated IRB 120's camera: the selection view of a
Table 4.5 trial, every visible object's mask and class (:mod:`system.grasping.arm_view_dataset`).

    python scripts/make_arm_view_dataset.py --out data/grasp_arm_view --n-images 600
    python train.py experiment=maskrcnn_cpu_arm_view     # fine-tune the CPU Mask R-CNN on them

``--out`` is the dataset folder, written atomically; ``run.json`` beside the annotations
records the seed, the arguments and the code version. No frame shows a layout of Table 4.5.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs
from system.grasping.arm_view_dataset import write_arm_view_dataset

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = script_parser(__doc__, ROOT / "data" / "grasp_arm_view")  # --out: the dataset folder
    ap.add_argument("--n-images", type=int, default=600)
    ap.add_argument("--overwrite", action="store_true", help="replace an existing folder")
    args = ap.parse_args()
    stats = write_arm_view_dataset(args.out, args.n_images, seed=args.seed,
                                   overwrite=args.overwrite)
    write_outputs(args.out, RunOutputs(
        printed=f"{stats.images} arm-view images, {stats.objects} objects, "
                f"{stats.seconds:.1f} s", record={"generation": asdict(stats)}), args)


if __name__ == "__main__":
    main()
