"""Synthetic error-related potentials (thesis 1.3.2, 3.3.2).

The subject watches the robot link; at each observed action the link either behaves as
intended (``correct``) or commits an error (``error``: e.g. it crosses the target). An error
evokes the ErrP: a sharp error-related negativity (ERN) 50-100 ms after the event at Fz/Cz,
followed by the error positivity (Pe), frontocentral right after the ERN and
centroparietal 200-400 ms after the event. Correct actions evoke only a small visual
response. Annotations: ``error`` / ``correct`` at each action, ``fixation`` per trial.
"""

from __future__ import annotations

import numpy as np

from eegnets.synthetic import signals
from eegnets.synthetic.base import Event, SubjectHead, SyntheticEEG


class SyntheticErrP(SyntheticEEG):
    """ErrP recordings. ``snr``: ERN peak amplitude at Fz/Cz over the background std.
    ``error_rate``: share of actions that are errors."""

    paradigm = "errp"

    def __init__(self, error_rate: float = 0.3, actions_per_trial: int = 5,
                 soa_s: float = 1.5, snr: float = 0.8, fixation_s: float = 2.0,
                 blank_s: float = 2.0, **kwargs) -> None:
        super().__init__(snr=snr, **kwargs)
        if not 0.0 < error_rate < 1.0:
            raise ValueError(f"error_rate must be in (0, 1), got {error_rate}")
        if soa_s < 0.8:
            raise ValueError(f"soa_s must leave room for the 0.8 s ErrP, got {soa_s}")
        self.error_rate = error_rate
        self.actions_per_trial = actions_per_trial
        self.soa_s, self.fixation_s, self.blank_s = soa_s, fixation_s, blank_s

    def _task_profile(self, rng: np.random.Generator, head: SubjectHead) -> dict:
        frontocentral = 0.9 * (0.5 * head.source_under("Fz", 1.0)
                               + 0.5 * head.source_under("Cz", 1.0))
        centroparietal = 0.9 * (0.5 * head.source_under("Cz", 1.0)
                                + 0.5 * head.source_under("Pz", 1.0))
        return {"ern_pattern": head.project(frontocentral, width_m=0.05),
                "pe_pattern": head.project(centroparietal, width_m=0.05),
                "ern_latency_s": rng.uniform(0.05, 0.10),
                "pe_latency_s": rng.uniform(0.25, 0.35),
                "gain": rng.lognormal(0.0, 0.25)}

    def _schedule(self, rng: np.random.Generator) -> tuple[list[Event], float]:
        events, t = [], 1.0
        for i in range(self.trials_per_session):
            events.append(Event(t, self.fixation_s, "fixation", {"trial": i}))
            t += self.fixation_s + self.blank_s
            for _ in range(self.actions_per_trial):
                kind = "error" if rng.random() < self.error_rate else "correct"
                events.append(Event(t, 0.1, kind, {"trial": i}))
                t += self.soa_s
        return events, t + 1.0

    def _task_signal(self, n: int, events: list[Event], head: SubjectHead, profile: dict,
                     rng: np.random.Generator) -> np.ndarray:
        sf = self.sfreq
        out = np.zeros((len(self.channels), n))
        ern_w = profile["ern_pattern"] / profile["ern_pattern"].max()
        pe_w = profile["pe_pattern"] / profile["pe_pattern"].max()
        amp_uv = self.snr * self.background.background_uv * profile["gain"]
        span = int(0.8 * sf)
        t = np.arange(span) / sf
        for ev in events:
            if ev.description != "error":
                continue
            start = int(round(ev.onset_s * sf))
            stop = min(start + span, n)
            jitter = rng.normal(0.0, 0.015)
            ern = -signals.gaussian_pulse(t, profile["ern_latency_s"] + jitter, 0.02)
            pe = 0.8 * signals.gaussian_pulse(t, profile["pe_latency_s"] + jitter, 0.06)
            amp = amp_uv * rng.uniform(0.6, 1.4)
            out[:, start:stop] += amp * (ern_w[:, None] * ern[: stop - start]
                                         + pe_w[:, None] * pe[: stop - start])
        return out
