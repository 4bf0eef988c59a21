"""Wall time of one simulated grasp trial (scene generation, both stages of 4.3.3, lift and
hold), with the ground-truth rectangle and simulator-truth masks so that no network's time is
in it: the robot's share of a trial's machine time."""

from __future__ import annotations

import numpy as np

from bcirun.cli import RunOutputs
from bcirun.tables import markdown_table
from system.grasping.perception import SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles
from system.grasping.table_4_5 import outcome

TRIAL_CLASS = "cube"
TRIAL_LAYOUT = "single"


def trial_benchmark(n_trials: int, seed: int) -> tuple[RunOutputs, float]:
    """Median wall time of ``n_trials`` single-object cube trials, seconds.

    Parameters
    ----------
    n_trials : int
        Trials timed, each on its own generated scene (the scene's setup included).
    seed : int
        Seed of the scenes, as Table 4.5's cells use it.

    Returns
    -------
    RunOutputs, float
        ``trials.csv`` (one row a trial: seconds, success, reason) with its Markdown, and the
        median wall time in seconds.
    """
    predictor, perception = GroundTruthRectangles(), SimulatorTruth()
    outcomes = [outcome(predictor, perception, TRIAL_LAYOUT, TRIAL_CLASS, t, seed)
                for t in range(n_trials)]
    rows = [{"trial": t, "wall_s": round(o.wall_s, 3), "success": o.executed,
             "reason": o.reason or ""} for t, o in enumerate(outcomes)]
    median_s = float(np.median([r["wall_s"] for r in rows]))
    table = markdown_table(list(rows[0]), [list(r.values()) for r in rows])
    return RunOutputs(tables={"trials.csv": rows}, texts={"trials.md": table + "\n"},
                      printed=table), median_s
