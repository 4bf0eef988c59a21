"""The robot benchmarks time every pose and trial they are given and end with their machine
lines."""

from __future__ import annotations

import re

from system.grasping.benchmark import trial_benchmark
from system.robot.benchmark import WARMUP, kinematics_benchmark


def test_the_benchmark_times_each_pose_and_ends_with_the_ik_line() -> None:
    outputs = kinematics_benchmark(n_poses=5, seed=0)
    rows = outputs.tables["kinematics.csv"]
    assert [r["call"] for r in rows] == ["inverse_kinematics", "forward_kinematics"]
    assert all(r["runs"] == 5 and r["warmup"] == WARMUP for r in rows)
    assert all(0 < r["median_us"] <= r["p90_us"] for r in rows)
    last = outputs.printed.splitlines()[-1]
    assert re.fullmatch(r"ik: \d+\.\d us", last)
    assert float(last.split()[1]) == rows[0]["median_us"]


def test_the_trial_benchmark_times_whole_trials() -> None:
    """One ground-truth cube trial: it succeeds, and its wall time is the median reported."""
    outputs, median_s = trial_benchmark(n_trials=1, seed=0)
    (row,) = outputs.tables["trials.csv"]
    assert row["success"] and row["reason"] == ""
    assert median_s == row["wall_s"] > 0
