"""Machine time per online trial, by module (decoding, detection, grasp network, kinematics).

    python scripts/bench_online.py [--subject 1] [--trials 6] [--oognet oognet.pt] [--out DIR]

Needs the decoders of `python train.py experiment=mi_online` / `p300_online` (see
docs/online.md). Excludes the simulated human and the arm's motion
(``system.online.benchmark``). Ends with one line per module and
``machine-time: <s> s per trial``; writes bench_online.csv, bench_online.md and run.json.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.online.benchmark import add_arguments, bench_online


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/online/bench")).parse_args()
    write_outputs(args.out, bench_online(args), args)


if __name__ == "__main__":
    main()
