"""Decode a recorded file replayed over LSL in real time, on moving windows.

    python scripts/replay_decode.py --recording sub-01.fif \
        --decoder outputs/online_decoders/mi/checkpoints/sub-01_run-0.ckpt [--seconds 30]

The file is streamed by mne-lsl's PlayerLSL and read by the online system's inlet and window
decoder (``system.online.replay``), the path a live amplifier's samples take. Writes
decisions.csv (time, label, probabilities per window) and run.json.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.online.replay import add_arguments, replay_decode


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/online/replay", seed=None)).parse_args()
    write_outputs(args.out, replay_decode(args), args)


if __name__ == "__main__":
    main()
