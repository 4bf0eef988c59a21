"""Wall time of one simulated grasp trial (scene generation, both stages of 4.3.3, lift and
hold), with the ground-truth rectangle and simulator-truth masks so that no network's time is
in it: the robot's share of a trial's machine time."""

from __future__ import annotations

import time

import numpy as np

from bcirun.cli import RunOutputs
from bcirun.tables import markdown_table
from system.grasping.perception import SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles
from system.grasping.scene import CLASS_NAMES, LAYOUTS, generated_scene
from system.grasping.trial import run_trial

TRIAL_CLASS = "cube"
TRIAL_LAYOUT = "single"


def trial_benchmark(n_trials: int, seed: int) -> tuple[RunOutputs, float]:
    """Median wall time of ``n_trials`` single-object cube trials, seconds.

    Parameters
    ----------
    n_trials : int
        Trials timed, each on its own generated scene (the scene's setup included).
    seed : int
        Seed of the scenes (as :func:`system.grasping.table_4_5.run_cell` seeds them).

    Returns
    -------
    RunOutputs, float
        ``trials.csv`` (one row a trial: seconds, success, reason, simulated seconds) with
        its Markdown, and the median wall time in seconds.
    """
    key = (CLASS_NAMES.index(TRIAL_CLASS), LAYOUTS.index(TRIAL_LAYOUT))
    rows = []
    for t in range(n_trials):
        start = time.perf_counter()
        scene = generated_scene(TRIAL_LAYOUT, TRIAL_CLASS, seed, (*key, t))
        try:
            result = run_trial(scene, SimulatorTruth(), GroundTruthRectangles(),
                               rng=np.random.default_rng((seed, *key, t)))
        finally:
            scene.close()
        rows.append({"trial": t, "wall_s": round(time.perf_counter() - start, 3),
                     "success": result.success, "reason": result.reason or "",
                     "simulated_s": round(result.simulated_s, 2)})
    median_s = float(np.median([r["wall_s"] for r in rows]))
    table = markdown_table(list(rows[0]), [list(r.values()) for r in rows])
    return RunOutputs(tables={"trials.csv": rows}, texts={"trials.md": table + "\n"},
                      printed=table), median_s
