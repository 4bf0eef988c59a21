"""The evaluator (mAPg + pycocotools detection mAP + top-1 grasp success) timed on synthetic
input, and the pybullet scene generator's scenes per second.

The evaluator input: per image 3-5 objects with 6 ground-truth grasps each, and one detection
per object (jittered box and grasp) plus one false positive.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bcirun.timing import Timing, time_calls
from oognet.metrics.mapg import GraspEvaluation, GroundTruth, Predictions, evaluate
from oognet.sim.generate import GenerationStats, generate_dataset


def synthetic_eval_input(n_images: int, seed: int = 0
                         ) -> tuple[list[GroundTruth], list[Predictions]]:
    """Ground truth and predictions of ``n_images`` images, as the module docstring says."""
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


@dataclass
class EvaluatorBench:
    """One timed evaluation (no warm-up: the first call is the one a user waits for)."""

    n_images: int
    n_objects: int
    timing: Timing
    evaluation: GraspEvaluation


def bench_evaluator(n_images: int, seed: int = 0) -> EvaluatorBench:
    """Time :func:`oognet.metrics.mapg.evaluate` once on :func:`synthetic_eval_input`."""
    gts, preds = synthetic_eval_input(n_images, seed)
    result: list[GraspEvaluation] = []
    timing = time_calls(lambda _: result.append(evaluate(gts, preds)), [None], warmup=0)
    return EvaluatorBench(n_images, sum(len(g.labels) for g in gts), timing, result[0])


def bench_generator(scenes: int, seed: int = 123, workers: int | None = None) -> GenerationStats:
    """Render ``scenes`` scenes into a temporary folder; their statistics and timing.

    ``workers``: rendering processes, as :func:`~oognet.sim.generate.generate_dataset` takes
    them (``None``: one per available CPU); the scenes are the same for any number.
    """
    with tempfile.TemporaryDirectory() as tmp:
        return generate_dataset(Path(tmp) / "bench", n_images=scenes, seed=seed, progress=False,
                                n_preview=0, workers=workers)
