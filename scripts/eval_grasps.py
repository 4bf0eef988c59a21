"""Evaluate grasp predictions on a dataset: mAPg (4.7.3), detection mAP, top-1 grasp success.

    python scripts/eval_grasps.py --dataset data/grasp_sim --predictions preds.json \
        [--split test --seed 0] [--figure preds.png]

``--split test`` evaluates the test part of the datamodule's 4:1 split for ``--seed``;
``--split all`` every image. ``--figure`` draws predictions over a few images (Figs. 4.19-4.28).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from oognet.data.datamodule import split_image_ids
from oognet.data.dataset import GraspDataset
from oognet.data.visualize import save_figure
from oognet.metrics.mapg import evaluate
from oognet.metrics.results_file import ground_truth, load_predictions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--predictions", required=True)
    ap.add_argument("--split", choices=["test", "all"], default="test")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figure", help="PNG of predictions over the first few evaluated images")
    ap.add_argument("--figure-images", type=int, default=4)
    args = ap.parse_args()
    ds = GraspDataset(args.dataset)
    all_ids = [im["id"] for im in ds.coco["images"]]
    ids = split_image_ids(all_ids, args.seed)[1] if args.split == "test" else all_ids
    start = time.perf_counter()
    gts = ground_truth(ds.coco, ids)
    preds, n_other = load_predictions(args.predictions, ids, set(all_ids))
    ev = evaluate(gts, preds)
    seconds = time.perf_counter() - start
    print(f"{len(ids)} images, {sum(ev.n_ground_truth.values())} objects, "
          f"{sum(len(p.labels) for p in preds)} detections ({seconds:.2f} s); "
          f"{n_other} detections on images outside the split left out")
    print(f"{'class':<16}{'n_gt':>6}{'APg':>8}")
    for c, ap_c in ev.ap_per_class.items():
        print(f"{ds.categories[c]:<16}{ev.n_ground_truth[c]:>6}{100 * ap_c:>8.1f}")
    print(f"{'mAPg':<22}{100 * ev.mapg:>8.1f}")
    print(f"{'detection mAP':<22}{100 * ev.detection_map:>8.1f}   (COCO AP@[.5:.95])")
    print(f"{'detection AP50':<22}{100 * ev.detection_ap50:>8.1f}")
    print(f"{'top-1 grasp success':<22}{100 * ev.top1_grasp_success:>8.1f}   (% of objects)")
    print("top-1 outcomes (objects): "
          + ", ".join(f"{name} {n}" for name, n in ev.top1_outcomes.items()))
    errors = ev.top1_angle_errors_deg
    if errors.size:
        print(f"orientation error of the {errors.size} top-1 grasps that overlap a rectangle: "
              f"median {np.median(errors):.1f}°, 90th percentile {np.percentile(errors, 90):.1f}°")
    if args.figure:
        index = {im_id: k for k, im_id in enumerate(ds.image_ids)}
        panels = []
        for im_id, p in list(zip(ids, preds, strict=True))[:args.figure_images]:
            s = ds.raw(index[im_id])
            panels.append({"rgb": s["rgb"], "boxes": p.boxes, "grasps": p.grasps,
                           "grasp_object": list(range(len(p.boxes))),
                           "labels": [f"{ds.categories[int(c)]} {sc:.2f}"
                                      for c, sc in zip(p.labels, p.scores, strict=True)],
                           "title": f"image {im_id}: predictions"})
        save_figure(panels, args.figure)
        print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
