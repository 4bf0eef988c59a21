"""The EEG decoders of the online system on windows of a continuous stream (4.5.3).

A :class:`WindowDecoder` wraps an :class:`eegnets.decoder.EEGDecoder` checkpoint written by
``python train.py`` (``checkpoints/sub-XX_run-R.ckpt``; the experiments ``mi_online`` and
``p300_online``). The checkpoint carries its paradigm (channels, band, window), so the
online filter is the training one: CAR over every channel of the stream, then the causal
band-pass, sample by sample (:class:`eegnets.preprocessing.StreamingFilter`, the same
samples as the causal filter of training). Windows are cut from the filtered buffer at the
paradigm's ``[tmin_s, tmax_s]`` after an onset and decided in one batch. A decision whose
highest probability is below ``min_probability`` is "unsure" and issues no command.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from eegnets.decoder import EEGDecoder
from eegnets.preprocessing import BandpassSpec, StreamingFilter

UNSURE = "unsure"


@dataclass(frozen=True)
class Decision:
    """One decoded window: the class (or :data:`UNSURE`), every class' probability."""

    label: str
    probabilities: dict[str, float]

    @property
    def probability(self) -> float:
        """The probability of the decided class (the highest one when unsure)."""
        return max(self.probabilities.values())


class WindowDecoder:
    """An EEG decoder applied to windows of a stream with channels ``stream_channels``.

    Parameters
    ----------
    decoder : EEGDecoder
        A trained decoder whose ``hparams.paradigm`` holds its band, picks and window.
    stream_channels : sequence of str
        The stream's channels, in order; must include the decoder's channels.
    sfreq : float
        The stream's sampling rate (Hz); must equal the paradigm's.
    min_probability : float
        Decisions below this probability are :data:`UNSURE`.
    buffer_s : float
        Filtered samples kept for windows (s).
    """

    def __init__(self, decoder: EEGDecoder, stream_channels: Sequence[str], sfreq: float,
                 min_probability: float = 0.5, buffer_s: float = 60.0) -> None:
        paradigm = decoder.hparams.get("paradigm")
        if not paradigm:
            raise ValueError("the decoder's checkpoint holds no paradigm (band, picks, window); "
                             "train it with this project's train.py")
        self.name = str(paradigm["name"])
        if not np.isclose(float(paradigm["sfreq"]), sfreq):
            raise ValueError(f"{self.name} decoder: trained at {paradigm['sfreq']} Hz, the "
                             f"stream runs at {sfreq} Hz")
        missing = [ch for ch in decoder.ch_names if ch not in stream_channels]
        if missing:
            raise ValueError(f"{self.name} decoder: channel(s) {missing} are not in the stream "
                             f"({list(stream_channels)})")
        if not 0.0 <= min_probability < 1.0:
            raise ValueError(f"min_probability must be in [0, 1), got {min_probability}")
        self.decoder = decoder.eval()
        self.class_names = list(decoder.class_names)
        self.sfreq = float(sfreq)
        self.picks = [list(stream_channels).index(ch) for ch in decoder.ch_names]
        self.offset = int(round(float(paradigm["tmin_s"]) * sfreq))
        self.n_times = int(decoder.net.n_times)
        self.min_probability = min_probability
        self._band, self._n_channels = BandpassSpec(**paradigm["band"]), len(stream_channels)
        self._buffer = np.zeros((self._n_channels, int(buffer_s * sfreq)), dtype=np.float32)
        self.reset()
        self.decoder.predict_proba(np.zeros((1, len(self.picks), self.n_times)))  # warm-up

    def reset(self) -> None:
        """Forget the stream (filter state and buffer), e.g. between trials."""
        self.filter = StreamingFilter(self._band, self.sfreq, self._n_channels)
        self._buffer[:] = 0.0
        self.n_seen = 0  # samples fed since the start (the buffer's end, absolute)

    @classmethod
    def from_checkpoint(cls, path: str | os.PathLike[str], stream_channels: Sequence[str],
                        sfreq: float, min_probability: float = 0.5) -> WindowDecoder:
        """Load a checkpoint of ``python train.py``; a missing file says how to make one."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"decoder checkpoint {path} not found: train one with `python train.py "
                "experiment=mi_online` (or p300_online) and pass its checkpoints/ folder")
        decoder = EEGDecoder.load_from_checkpoint(path, map_location="cpu", weights_only=False)
        return cls(decoder, stream_channels, sfreq, min_probability)

    @property
    def window_s(self) -> float:
        """From an onset to the end of its window (s)."""
        return (self.offset + self.n_times) / self.sfreq

    def feed(self, chunk_v: np.ndarray) -> None:
        """Filter and keep a (n_channels, n) chunk of the stream (volts)."""
        out = self.filter(np.asarray(chunk_v, dtype=float)).astype(np.float32)
        n = out.shape[1]
        size = self._buffer.shape[1]
        if n >= size:
            self._buffer[:] = out[:, -size:]
        else:
            self._buffer = np.roll(self._buffer, -n, axis=1)
            self._buffer[:, size - n:] = out
        self.n_seen += n

    def window(self, onset: int) -> np.ndarray:
        """The (n_picks, n_times) window of the event at absolute sample ``onset``."""
        start = onset + self.offset
        stop = start + self.n_times
        first = self.n_seen - self._buffer.shape[1]
        if stop > self.n_seen or start < max(first, 0):
            raise ValueError(f"{self.name} decoder: samples {start}-{stop} are not in the buffer "
                             f"({max(first, 0)}-{self.n_seen})")
        return self._buffer[self.picks, start - first:stop - first]

    def decide(self, onsets: Sequence[int]) -> list[Decision]:
        """Decisions for the windows at ``onsets`` (absolute samples), in one batch."""
        if not len(onsets):
            return []
        x = torch.from_numpy(np.stack([self.window(o) for o in onsets]))
        probs = self.decoder.predict_proba(x).numpy()
        out = []
        for p in probs:
            k = int(np.argmax(p))
            label = self.class_names[k] if p[k] >= self.min_probability else UNSURE
            out.append(Decision(label, dict(zip(self.class_names, map(float, p), strict=True))))
        return out
