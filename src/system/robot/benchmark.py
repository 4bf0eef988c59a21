"""Timing of the IRB 120 kinematics: closed-form IK (every branch, the nearest chosen) on
random reachable poses, and forward kinematics, through the project's one timing helper."""

from __future__ import annotations

import platform

import numpy as np

from bcirun.cli import RunOutputs
from bcirun.tables import markdown_table
from bcirun.timing import time_calls
from system.robot.irb120_spec import joint_limits_rad
from system.robot.kinematics import forward_kinematics, inverse_kinematics

WARMUP = 20  # untimed calls before the timed ones


def kinematics_benchmark(n_poses: int, seed: int) -> RunOutputs:
    """Median and p90 time per IK solve and per FK call, microseconds.

    Parameters
    ----------
    n_poses : int
        Random configurations inside the joint limits; the IK target is each one's flange
        pose, solved from a start configuration 0.1 rad (s.d.) away, so every target is
        reachable.
    seed : int
        Seed of the configurations.

    Returns
    -------
    RunOutputs
        ``kinematics.csv``, its Markdown, and the printed table ending with the machine-readable
        line ``ik: <median us> us``.
    """
    rng = np.random.default_rng(seed)
    lower, upper = joint_limits_rad()
    configs = rng.uniform(lower, upper, (n_poses, 6))
    problems = [(forward_kinematics(q), np.clip(q + rng.normal(0, 0.1, 6), lower, upper))
                for q in configs]
    ik = time_calls(lambda p: inverse_kinematics(*p), problems, warmup=WARMUP)
    fk = time_calls(forward_kinematics, list(configs), warmup=WARMUP)
    machine = platform.processor() or platform.machine()
    rows = [{"call": name, "median_us": round(1000 * t.median_ms, 1),
             "p90_us": round(1000 * t.p90_ms, 1), "runs": t.runs, "warmup": t.warmup,
             "machine": machine}
            for name, t in (("inverse_kinematics", ik), ("forward_kinematics", fk))]
    table = markdown_table(list(rows[0]), [list(r.values()) for r in rows])
    return RunOutputs(tables={"kinematics.csv": rows}, texts={"kinematics.md": table + "\n"},
                      printed=f"{table}\nik: {1000 * ik.median_ms:.1f} us")
