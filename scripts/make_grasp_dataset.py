"""Render the multi-object RGB-D grasp dataset (thesis 4.6.1) with pybullet.

    python scripts/make_grasp_dataset.py --out data/grasp_sim            # 784 images
    python scripts/make_grasp_dataset.py --out data/grasp_tiny --tiny    # 6 images

``--out`` is the dataset folder (``annotations.json``, ``rgb/``, ``depth/``, the preview),
written atomically and checked for consistency (:mod:`oognet.sim.generate`,
:mod:`oognet.data.consistency`); ``run.json`` beside them records the seed, the arguments and
the code version.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs
from oognet.data.consistency import check_consistency
from oognet.sim.generate import PREVIEW_FILE, THESIS_N_IMAGES, generate_dataset

ROOT = Path(__file__).resolve().parents[1]
TINY_N_IMAGES = 6


def main() -> None:
    ap = script_parser(__doc__, ROOT / "data" / "grasp_sim")  # --out: the dataset folder
    ap.add_argument("--n-images", type=int, default=THESIS_N_IMAGES)
    ap.add_argument("--tiny", action="store_true", help=f"{TINY_N_IMAGES} images, for tests")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing folder")
    ap.add_argument("--workers", type=int, default=None,
                    help="rendering processes (default: one per CPU; the data are the same)")
    args = ap.parse_args()
    n = TINY_N_IMAGES if args.tiny else args.n_images
    stats = generate_dataset(args.out, n_images=n, seed=args.seed, overwrite=args.overwrite,
                             workers=args.workers)
    counts = check_consistency(args.out)
    write_outputs(args.out, RunOutputs(
        printed=f"{stats.images} images ({stats.overlapping_images} overlapping), "
                f"{stats.objects} objects, {stats.grasps} grasps; {stats.attempts} scene "
                f"attempts; {stats.seconds:.1f} s = {stats.scenes_per_s:.2f} scenes/s; "
                f"consistency ok {counts}\npreview: {args.out / PREVIEW_FILE}",
        record={"generation": asdict(stats), "consistency": counts}), args)


if __name__ == "__main__":
    main()
