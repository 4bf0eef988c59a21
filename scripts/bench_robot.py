"""Benchmark of the IRB 120 kinematics: time per closed-form IK solve and per FK call.

    python scripts/bench_robot.py [--poses 2000] [--seed 0] [--out DIR]

Ends with the machine-readable line ``ik: <median us> us``. Writes kinematics.csv,
kinematics.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.robot.benchmark import kinematics_benchmark


def main() -> None:
    ap = script_parser(__doc__, "outputs/bench_robot")
    ap.add_argument("--poses", type=int, default=2000, help="random reachable poses timed")
    args = ap.parse_args()
    outputs = kinematics_benchmark(args.poses, args.seed)
    write_outputs(args.out, outputs, args)


if __name__ == "__main__":
    main()
