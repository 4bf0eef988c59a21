"""Synthetic SSVEP recordings (thesis 1.3.4, 2.2.1, 2.4.2; Tables 2.2 and 2.5).

Each trial: fixation 2 s, blank 2 s, then the subject gazes for ``stimulus_s`` at one of the
flickering sources (7, 10 and 12 Hz in the thesis, 2.4.2.2). The occipital cortex follows
the flicker: a response at the stimulus frequency and its harmonics, largest at O1/O2,
building up over ~0.3 s after gaze onset, with a per-trial phase. Annotations: the class name
``"<f>Hz"`` at gaze onset, ``fixation`` at trial start.
"""

from __future__ import annotations

import numpy as np

from eegnets.synthetic import signals
from eegnets.synthetic.base import Event, SubjectHead, SyntheticEEG


def ssvep_class(freq_hz: float) -> str:
    """Annotation / class name of a stimulus frequency: 7.0 -> ``"7Hz"``."""
    return f"{freq_hz:g}Hz"


class SyntheticSSVEP(SyntheticEEG):
    """SSVEP recordings. ``snr``: amplitude of the fundamental at O1/O2 over the broadband
    background standard deviation; harmonics follow ``harmonic_gains`` (relative)."""

    paradigm = "ssvep"

    def __init__(self, frequencies_hz: tuple[float, ...] | list[float] = (7.0, 10.0, 12.0),
                 snr: float = 0.3, harmonic_gains: tuple[float, ...] | list[float] = (1.0, 0.5,
                                                                                       0.25),
                 stimulus_s: float = 4.0, fixation_s: float = 2.0, blank_s: float = 2.0,
                 pause_s: tuple[float, float] = (1.0, 2.0), **kwargs) -> None:
        super().__init__(snr=snr, **kwargs)
        if not frequencies_hz or min(frequencies_hz) <= 0:
            raise ValueError(f"frequencies_hz must be positive, got {frequencies_hz}")
        top = max(frequencies_hz) * len(harmonic_gains)
        if top >= self.sfreq / 2:
            raise ValueError(f"harmonic {top} Hz is above Nyquist ({self.sfreq / 2} Hz)")
        self.frequencies_hz = tuple(float(f) for f in frequencies_hz)
        self.harmonic_gains = tuple(harmonic_gains)
        self.stimulus_s, self.fixation_s, self.blank_s = stimulus_s, fixation_s, blank_s
        self.pause_s = tuple(pause_s)

    @property
    def classes(self) -> tuple[str, ...]:
        return tuple(ssvep_class(f) for f in self.frequencies_hz)

    def _task_profile(self, rng: np.random.Generator, head: SubjectHead) -> dict:
        occipital = 0.5 * (head.source_under("O1") + head.source_under("O2"))
        return {"pattern": head.project(occipital, width_m=0.05),
                "gain": rng.lognormal(0.0, 0.25),
                "latency_s": rng.uniform(0.1, 0.3)}

    def _schedule(self, rng: np.random.Generator) -> tuple[list[Event], float]:
        freqs = rng.permutation(np.resize(np.array(self.frequencies_hz),
                                          self.trials_per_session))
        events, t = [], 1.0
        for i, f in enumerate(freqs):
            events.append(Event(t, self.fixation_s, "fixation", {"trial": i}))
            onset = t + self.fixation_s + self.blank_s
            events.append(Event(onset, self.stimulus_s, ssvep_class(f), {"trial": i}))
            t = onset + self.stimulus_s + rng.uniform(*self.pause_s)
        return events, t + 1.0

    def _task_signal(self, n: int, events: list[Event], head: SubjectHead, profile: dict,
                     rng: np.random.Generator) -> np.ndarray:
        sf = self.sfreq
        out = np.zeros((len(self.channels), n))
        w = profile["pattern"] / profile["pattern"].max()
        amp_uv = self.snr * self.background.background_uv * profile["gain"]
        freq_of = {ssvep_class(f): f for f in self.frequencies_hz}
        t = np.arange(n) / sf
        for ev in events:
            if ev.description not in freq_of:
                continue
            f = freq_of[ev.description]
            start = int((ev.onset_s + profile["latency_s"]) * sf)
            stop = int((ev.onset_s + ev.duration_s) * sf)
            window = signals.ramp_window(n, start, stop, int(0.3 * sf))
            seg = slice(max(start, 0), min(stop, n))
            phase = rng.uniform(0, 2 * np.pi)
            wave = sum(g * np.sin(2 * np.pi * (k + 1) * f * t[seg] + (k + 1) * phase)
                       for k, g in enumerate(self.harmonic_gains))
            out[:, seg] += amp_uv * w[:, None] * (window[seg] * wave)
        return out
