"""Benchmarks of issue 4: pybullet scenes generated per second, and evaluator (mAPg +
pycocotools detection mAP + top-1 grasp success) time for 1,000 images.

    python scripts/bench_grasp.py [--scenes 20] [--eval-images 1000]

The evaluator input is synthetic: per image 3-5 objects with 6 ground-truth grasps each, and
one detection per object (jittered box and grasp) plus one false positive.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from oognet.metrics.mapg import GroundTruth, Predictions, evaluate
from oognet.sim.generate import generate_dataset


def synthetic_eval_input(n_images: int, seed: int = 0):
    """Ground truth and predictions as described in the module docstring."""
    rng = np.random.default_rng(seed)
    gts, preds = [], []
    for _ in range(n_images):
        k = int(rng.integers(3, 6))
        xy = rng.uniform(60, 500, (k, 2))
        size = rng.uniform(40, 120, (k, 2))
        boxes = np.column_stack([xy, xy + size])
        labels = rng.choice(17, k, replace=False) + 1
        centres = (boxes[:, :2] + boxes[:, 2:]) / 2
        grasps = [np.column_stack([c + rng.normal(0, 5, (6, 2)), rng.uniform(20, 50, 6),
                                   rng.uniform(8, 15, 6), rng.uniform(-np.pi / 2, np.pi / 2, 6)])
                  for c in centres]
        gts.append(GroundTruth(boxes, labels, grasps))
        pg = np.array([g[rng.integers(6)] + np.r_[rng.normal(0, 4, 2), 0, 0,
                                                  rng.normal(0, 0.3)] for g in grasps])
        fp_box = np.r_[rng.uniform(0, 400, 2), 0, 0]
        fp_box[2:] = fp_box[:2] + 50
        preds.append(Predictions(
            boxes=np.vstack([boxes + rng.normal(0, 6, boxes.shape), fp_box]),
            labels=np.r_[labels, rng.integers(1, 18)], scores=rng.uniform(0, 1, k + 1),
            grasps=np.vstack([pg, [fp_box[0] + 25, fp_box[1] + 25, 30, 10, 0]])))
    return gts, preds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--eval-images", type=int, default=1000)
    args = ap.parse_args()
    gts, preds = synthetic_eval_input(args.eval_images)
    start = time.perf_counter()
    ev = evaluate(gts, preds)
    t = time.perf_counter() - start
    print(f"evaluator: {args.eval_images} images, {sum(len(g.labels) for g in gts)} objects: "
          f"{t:.2f} s (mAPg {100 * ev.mapg:.1f}, det mAP {100 * ev.detection_map:.1f}, "
          f"top-1 {100 * ev.top1_grasp_success:.1f})")
    if args.scenes:
        with tempfile.TemporaryDirectory() as tmp:
            st = generate_dataset(Path(tmp) / "bench", n_images=args.scenes, seed=123,
                                  progress=False, n_preview=0)
        print(f"generator: {st.images} scenes, {st.objects} objects, {st.grasps} grasps, "
              f"{st.attempts} attempts in {st.seconds:.1f} s = {st.scenes_per_s:.2f} scenes/s "
              f"(incl. the atomic write and final validation)")


if __name__ == "__main__":
    main()
