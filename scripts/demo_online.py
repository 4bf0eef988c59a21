"""Record one online trial (locating, choosing, grasping) as a video of what the user sees.

    python scripts/demo_online.py [--subject 1] [--layout multi-overlapping] [--target mug]
        [--lsl] [--out DIR]

Writes demo_online.mp4, frames/frame_*.png, trial.jsonl (the event log) and run.json
(``system.online.demo``); shows the frames in a window where a display exists. Needs the
decoders of `python train.py experiment=mi_online` / `p300_online` (docs/online.md).
With --lsl the user runs in its own process and its EEG comes over LSL in real time.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.online.demo import add_arguments, demo_online


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/online/demo")).parse_args()
    write_outputs(args.out, demo_online(args), args)


if __name__ == "__main__":
    main()
