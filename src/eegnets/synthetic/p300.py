"""Synthetic P300 oddball recordings (thesis 1.3.3, Algorithm 3, Table 2.6; protocol 4.5.2).

Each selection trial: fixation 2 s, blank 2 s, a 1 s cue naming the target object, then the
objects' centroids flash in random order (every object once per repetition, ``soa_s`` apart).
Every flash evokes a small visual response over O1/O2; a flash of the target also evokes a
P300: a positive peak 250-500 ms after the flash (subject mean latency around 360 ms, Table
2.6), largest at Pz, smaller at Cz and smallest at Fz, preceded by a small N2.
Annotations: ``target`` / ``nontarget`` at each flash with extras ``object``, ``trial``.
"""

from __future__ import annotations

import numpy as np

from eegnets.synthetic import signals
from eegnets.synthetic.base import Event, SubjectHead, SyntheticEEG


class SyntheticP300(SyntheticEEG):
    """P300 oddball recordings. ``snr``: single-trial P300 peak amplitude over the broadband
    background standard deviation at Pz. ``latency_s``: population mean P300 latency."""

    paradigm = "p300"

    def __init__(self, n_objects: int = 5, n_repetitions: int = 3, soa_s: float = 0.5,
                 flash_s: float = 0.1, latency_s: float = 0.36, snr: float = 0.5,
                 vep_uv: float = 3.0, fixation_s: float = 2.0, blank_s: float = 2.0,
                 cue_s: float = 1.0, **kwargs) -> None:
        super().__init__(snr=snr, **kwargs)
        if n_objects < 2:
            raise ValueError(f"an oddball needs n_objects >= 2, got {n_objects}")
        if not 0.25 <= latency_s <= 0.5:
            raise ValueError(f"latency_s must lie in the P300 window 0.25-0.5 s, got {latency_s}")
        self.n_objects = n_objects
        self.n_repetitions = n_repetitions
        self.soa_s = soa_s
        self.flash_s = flash_s
        self.latency_s = latency_s
        self.vep_uv = vep_uv
        self.fixation_s = fixation_s
        self.blank_s = blank_s
        self.cue_s = cue_s

    def _task_profile(self, rng: np.random.Generator, head: SubjectHead) -> dict:
        parietal = 0.9 * (0.85 * head.source_under("Pz", 1.0)
                          + 0.15 * head.source_under("Cz", 1.0))
        occipital = 0.5 * (head.source_under("O1") + head.source_under("O2"))
        return {
            "latency_s": float(np.clip(rng.normal(self.latency_s, 0.025), 0.28, 0.46)),
            "width_s": rng.uniform(0.05, 0.08),
            "gain": rng.lognormal(0.0, 0.25),
            "p300_pattern": head.project(parietal, width_m=0.05),
            "vep_pattern": head.project(occipital, width_m=0.05),
        }

    def _schedule(self, rng: np.random.Generator) -> tuple[list[Event], float]:
        events, t = [], 1.0
        for i in range(self.trials_per_session):
            target = int(rng.integers(self.n_objects))
            events.append(Event(t, self.fixation_s, "fixation", {"trial": i}))
            t += self.fixation_s + self.blank_s
            events.append(Event(t, self.cue_s, "cue", {"trial": i, "object": target}))
            t += self.cue_s
            for _ in range(self.n_repetitions):
                for obj in rng.permutation(self.n_objects):
                    kind = "target" if obj == target else "nontarget"
                    events.append(Event(t, self.flash_s, kind, {"trial": i, "object": int(obj)}))
                    t += self.soa_s
            t += 1.0
        return events, t + 1.0

    def _task_signal(self, n: int, events: list[Event], head: SubjectHead, profile: dict,
                     rng: np.random.Generator) -> np.ndarray:
        sf = self.sfreq
        out = np.zeros((len(self.channels), n))
        p300_w = profile["p300_pattern"] / profile["p300_pattern"].max()
        vep_w = profile["vep_pattern"] / profile["vep_pattern"].max()
        amp_uv = self.snr * self.background.background_uv * profile["gain"]
        span = int(0.8 * sf)
        t = np.arange(span) / sf
        vep = 0.6 * signals.gaussian_pulse(t, 0.10, 0.02) - signals.gaussian_pulse(t, 0.17, 0.025)
        for ev in events:
            if ev.description not in ("target", "nontarget"):
                continue
            start = int(round(ev.onset_s * sf))
            stop = min(start + span, n)
            out[:, start:stop] += self.vep_uv * vep_w[:, None] * vep[: stop - start]
            if ev.description == "target":
                lat = profile["latency_s"] + rng.normal(0.0, 0.04)
                wave = (signals.gaussian_pulse(t, lat, profile["width_s"])
                        - 0.3 * signals.gaussian_pulse(t, lat - 0.11, 0.025))
                amp = amp_uv * rng.uniform(0.5, 1.5)
                out[:, start:stop] += amp * p300_w[:, None] * wave[: stop - start]
        return out
