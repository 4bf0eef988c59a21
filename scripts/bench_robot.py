"""Benchmark of the simulated IRB 120: time per IK solve and FK call, and per grasp trial.

    python scripts/bench_robot.py [--poses 2000] [--trials 5] [--seed 0] [--out DIR]

A trial is a single-object cube trial with the ground-truth rectangle and simulator-truth
masks (no network). Ends with the machine-readable lines ``ik: <median us> us`` and
``trial: <median s> s``. Writes kinematics.csv/.md, trials.csv/.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import RunOutputs, script_parser, write_outputs
from system.grasping.benchmark import trial_benchmark
from system.robot.benchmark import kinematics_benchmark


def main() -> None:
    ap = script_parser(__doc__, "outputs/bench_robot")
    ap.add_argument("--poses", type=int, default=2000, help="random reachable poses timed")
    ap.add_argument("--trials", type=int, default=5, help="grasp trials timed")
    args = ap.parse_args()
    kinematics = kinematics_benchmark(args.poses, args.seed)
    trials, trial_s = trial_benchmark(args.trials, args.seed)
    outputs = RunOutputs(tables={**kinematics.tables, **trials.tables},
                         texts={**kinematics.texts, **trials.texts},
                         printed=f"{trials.printed}\n\n{kinematics.printed}\n"
                                 f"trial: {trial_s:.2f} s")
    write_outputs(args.out, outputs, args)


if __name__ == "__main__":
    main()
