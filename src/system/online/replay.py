"""The decoding stages on a replayed recording (4.5.3): a file streamed over LSL in real
time (:func:`~system.online.lsl_io.replay`, mne-lsl's ``PlayerLSL``) read by the same inlet
and window decoder as a live amplifier, deciding on moving windows.

Without the system's cues a replayed stream has no trial onsets, so the decoder runs
free: one decision every ``step_s`` on the window ending at the newest sample, as a
self-paced BCI does (4.5.3's moving window). ``python scripts/replay_decode.py``.
"""

from __future__ import annotations

import argparse
import time
import uuid
from pathlib import Path

import mne

from bcirun.cli import RunOutputs
from system.online.decoding import WindowDecoder
from system.online.lsl_io import EEGInlet, replay


def moving_window_decisions(inlet: EEGInlet, decoder: WindowDecoder, seconds: float,
                            step_s: float = 0.5) -> list[dict]:
    """Read ``seconds`` of the stream and decide every ``step_s`` once a full window is in:
    rows of stream time (LSL clock, s, the window's last sample), label and probability."""
    rows = []
    next_at = decoder.offset + decoder.n_times
    clock_end = time.monotonic() + seconds
    while time.monotonic() < clock_end:
        data, stamps = inlet.wait_for(max(1, int(step_s * decoder.sfreq // 4)), timeout_s=5.0)
        decoder.feed(data)
        while decoder.n_seen >= next_at:
            onset = next_at - decoder.offset - decoder.n_times
            d = decoder.decide([onset])[0]
            lag = decoder.n_seen - next_at
            rows.append({"t_s": float(stamps[-1] - lag / decoder.sfreq), "label": d.label,
                         "probability": d.probability,
                         **{f"p_{k}": v for k, v in d.probabilities.items()}})
            next_at += int(round(step_s * decoder.sfreq))
    return rows


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/replay_decode.py``."""
    parser.add_argument("--recording", type=Path, required=True,
                        help="a file MNE reads (FIF, EDF, BDF, BrainVision, ...)")
    parser.add_argument("--decoder", type=Path, required=True,
                        help="a checkpoint of train.py (checkpoints/sub-XX_run-R.ckpt)")
    parser.add_argument("--seconds", type=float, default=30.0, help="how long to listen")
    parser.add_argument("--step-s", type=float, default=0.5, help="decision interval")
    parser.add_argument("--min-probability", type=float, default=0.5)
    return parser


def replay_decode(args: argparse.Namespace) -> RunOutputs:
    """Replay ``args.recording`` on LSL for ``args.seconds`` and decode it on moving
    windows with the checkpoint ``args.decoder``."""
    recording = Path(args.recording)
    if not recording.is_file():
        raise FileNotFoundError(f"recording {recording} not found")
    raw = mne.io.read_raw(recording, preload=True, verbose="warning")
    ch_names, sfreq = list(raw.ch_names), float(raw.info["sfreq"])
    decoder = WindowDecoder.from_checkpoint(args.decoder, ch_names, sfreq, args.min_probability)
    name = f"replay-{uuid.uuid4().hex[:8]}"
    player = replay(raw, name)
    try:
        with EEGInlet(name, ch_names, sfreq, timeout_s=10.0) as inlet:
            rows = moving_window_decisions(inlet, decoder, args.seconds, args.step_s)
    finally:
        player.stop()
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["label"]] = counts.get(r["label"], 0) + 1
    text = (f"{len(rows)} decisions of the {decoder.name} decoder on {args.seconds:.0f} s of "
            f"{recording.name} replayed over LSL, one every {args.step_s} s: "
            + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return RunOutputs(tables={"decisions.csv": rows}, printed=text,
                      record={"decisions": len(rows), "labels": counts})
