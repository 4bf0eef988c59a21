"""Benchmarks of the grasp data tools: pybullet scenes generated per second, evaluator time.

    python scripts/bench_grasp.py [--scenes 20] [--eval-images 1000] [--out outputs/bench_grasp]

The evaluator (mAPg + pycocotools detection mAP + top-1 grasp success) runs once on synthetic
input (:mod:`oognet.evaluation.evaluator_bench`); the generator renders ``--scenes`` scenes
(seed 123) into a temporary folder, its time including the atomic write and final validation.
Writes ``bench_grasp.csv``, ``bench_grasp.md`` and ``run.json`` into ``--out``.
"""

from __future__ import annotations

from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs
from bcirun.tables import markdown_table
from oognet.evaluation.evaluator_bench import bench_evaluator, bench_generator

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = script_parser(__doc__, ROOT / "outputs" / "bench_grasp")  # --seed: the evaluator input
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--eval-images", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=None,
                    help="generator processes (default: one per CPU)")
    args = ap.parse_args()
    b = bench_evaluator(args.eval_images, args.seed)
    ev, seconds = b.evaluation, b.timing.median_ms / 1000
    print(f"evaluator: {b.n_images} images, {b.n_objects} objects: {seconds:.2f} s (mAPg "
          f"{100 * ev.mapg:.1f}, det mAP {100 * ev.detection_map:.1f}, top-1 "
          f"{100 * ev.top1_grasp_success:.1f})")
    rows = [{"benchmark": "evaluator", "items": b.n_images, "seconds": round(seconds, 2),
             "per_s": round(b.n_images / seconds, 1), "threads": b.timing.threads}]
    if args.scenes:
        st = bench_generator(args.scenes, workers=args.workers)
        print(f"generator: {st.images} scenes, {st.objects} objects, {st.grasps} grasps, "
              f"{st.attempts} attempts in {st.seconds:.1f} s = {st.scenes_per_s:.2f} scenes/s "
              f"with {st.workers} worker(s) (incl. the atomic write and final validation)")
        rows.append({"benchmark": "generator", "items": st.images, "seconds": round(st.seconds, 1),
                     "per_s": round(st.scenes_per_s, 2), "threads": b.timing.threads})
    table = markdown_table(["benchmark", "items", "seconds", "per second"],
                           [[r["benchmark"], r["items"], r["seconds"], r["per_s"]] for r in rows])
    write_outputs(args.out, RunOutputs({"bench_grasp.csv": rows}, {"bench_grasp.md": table + "\n"}),
                  args)


if __name__ == "__main__":
    main()
