"""Render the multi-object RGB-D grasp dataset (thesis 4.6.1) with pybullet.

    python scripts/make_grasp_dataset.py --out data/grasp_sim            # 784 images
    python scripts/make_grasp_dataset.py --out data/grasp_tiny --tiny    # 6 images
"""

from __future__ import annotations

import argparse

from oognet.data.consistency import check_consistency
from oognet.sim.generate import PREVIEW_FILE, THESIS_N_IMAGES, generate_dataset

TINY_N_IMAGES = 6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", required=True, help="dataset folder to create")
    ap.add_argument("--n-images", type=int, default=THESIS_N_IMAGES)
    ap.add_argument("--tiny", action="store_true", help=f"{TINY_N_IMAGES} images, for tests")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--overwrite", action="store_true", help="replace an existing folder")
    args = ap.parse_args()
    n = TINY_N_IMAGES if args.tiny else args.n_images
    stats = generate_dataset(args.out, n_images=n, seed=args.seed, overwrite=args.overwrite)
    counts = check_consistency(args.out)
    print(f"{stats.images} images ({stats.overlapping_images} overlapping), {stats.objects} "
          f"objects, {stats.grasps} grasps; {stats.attempts} scene attempts; "
          f"{stats.seconds:.1f} s = {stats.scenes_per_s:.2f} scenes/s; consistency ok {counts}")
    print(f"preview: {args.out}/{PREVIEW_FILE}")


if __name__ == "__main__":
    main()
