"""Synthetic motor imagery (thesis 1.3.1, 2.2.2, Fig. 2.23; protocol of 4.5.2).

Three sensorimotor sources carry mu (8-12 Hz) and beta (13-24 Hz) rhythms: under C3 (left
hemisphere), C4 (right hemisphere) and Cz (vertex). Imagery desynchronises them (ERD):
left hand -> C4, right hand -> C3 (contralateral, with a weaker ipsilateral ERD), feet -> Cz.
When imagery ends, beta rebounds (ERS) over the desynchronised source. Rest has no change.

Protocol per trial (4.5.2): fixation cross 2 s, blank 2 s, cue + imagery (default 4 s), then
an inter-trial pause. Annotations: ``fixation`` at trial start, the class name at the cue.
"""

from __future__ import annotations

import numpy as np

from eegnets.synthetic import signals
from eegnets.synthetic.base import Event, SubjectHead, SyntheticEEG

MI_CLASSES: tuple[str, ...] = ("left", "right", "feet", "rest")
_MOTOR_SOURCES: tuple[str, ...] = ("C3", "C4", "Cz")
_CONTRALATERAL = {"left": "C4", "right": "C3", "feet": "Cz"}
_IPSILATERAL = {"left": "C3", "right": "C4"}


class SyntheticMotorImagery(SyntheticEEG):
    """Motor-imagery recordings with ERD/ERS of mu and beta rhythms.

    ``snr``: amplitude ratio of the resting sensorimotor rhythm (mu + beta) to the broadband
    background at the electrode above its source. ``erd_depth``: mean fractional amplitude
    drop during imagery (drawn per subject around it, and scaled per trial by the quality of
    the imagery, so that some subjects and some trials are poor, as in real recordings).
    With ``session_drift`` > 0 (see :class:`~eegnets.synthetic.base.SyntheticEEG`) each
    session also rescales the ERD depth by ``lognormal(0, session_drift)`` and each motor
    source's spatial pattern channel-wise by ``lognormal(0, session_drift)``.
    """

    paradigm = "mi"

    def __init__(self, classes: tuple[str, ...] | list[str] = ("left", "right", "feet"),
                 snr: float = 1.0, erd_depth: float = 0.7, ers_gain: float = 0.5,
                 ipsilateral: float = 0.3, imagery_s: float = 4.0, fixation_s: float = 2.0,
                 blank_s: float = 2.0, pause_s: tuple[float, float] = (1.5, 2.5),
                 **kwargs) -> None:
        super().__init__(snr=snr, **kwargs)
        unknown = [c for c in classes if c not in MI_CLASSES]
        if unknown or not classes:
            raise ValueError(f"classes must be a non-empty subset of {MI_CLASSES}, got {classes}")
        if not 0.0 <= erd_depth < 1.0:
            raise ValueError(f"erd_depth must be in [0, 1), got {erd_depth}")
        self.classes = tuple(classes)
        self.erd_depth = erd_depth
        self.ers_gain = ers_gain
        self.ipsilateral = ipsilateral
        self.imagery_s = imagery_s
        self.fixation_s = fixation_s
        self.blank_s = blank_s
        self.pause_s = tuple(pause_s)

    def _task_profile(self, rng: np.random.Generator, head: SubjectHead) -> dict:
        return {
            "mu_hz": rng.normal(10.5, 0.7),
            "beta_hz": rng.normal(19.0, 1.5),
            "beta_share": rng.uniform(0.4, 0.8),
            "depth": float(np.clip(self.erd_depth * rng.uniform(0.5, 1.4), 0.0, 0.95)),
            "quality": rng.uniform(2.0, 6.0),  # Beta(q, 1.5): how consistently trials work
            "erd_latency_s": rng.uniform(0.3, 0.8),
            "patterns": {ch: head.project(head.source_under(ch)) for ch in _MOTOR_SOURCES},
        }

    def _drift_profile(self, profile: dict, rng: np.random.Generator) -> dict:
        drift = self.session_drift
        depth = float(np.clip(profile["depth"] * rng.lognormal(0.0, drift), 0.0, 0.95))
        patterns = {ch: w * rng.lognormal(0.0, drift, w.shape)
                    for ch, w in profile["patterns"].items()}
        return {**profile, "depth": depth, "patterns": patterns}

    def _schedule(self, rng: np.random.Generator) -> tuple[list[Event], float]:
        labels = rng.permutation(np.resize(np.array(self.classes), self.trials_per_session))
        events, t = [], 1.0
        for i, label in enumerate(labels):
            events.append(Event(t, self.fixation_s, "fixation", {"trial": i}))
            cue = t + self.fixation_s + self.blank_s
            events.append(Event(cue, self.imagery_s, str(label), {"trial": i}))
            t = cue + self.imagery_s + rng.uniform(*self.pause_s)
        return events, t + 1.0

    def _task_signal(self, n: int, events: list[Event], head: SubjectHead, profile: dict,
                     rng: np.random.Generator) -> np.ndarray:
        sf = self.sfreq
        gain_mu = {ch: np.ones(n) for ch in _MOTOR_SOURCES}
        gain_beta = {ch: np.ones(n) for ch in _MOTOR_SOURCES}
        ramp = int(0.5 * sf)
        for ev in events:
            if ev.description not in _CONTRALATERAL:
                continue
            depth = profile["depth"] * rng.beta(profile["quality"], 1.5)
            start = int((ev.onset_s + profile["erd_latency_s"]) * sf)
            stop = int((ev.onset_s + ev.duration_s) * sf)
            erd = signals.ramp_window(n, start, stop, ramp)
            rebound = signals.ramp_window(n, stop + int(0.3 * sf), stop + int(1.3 * sf),
                                          int(0.3 * sf))
            targets = {_CONTRALATERAL[ev.description]: depth}
            if ev.description in _IPSILATERAL:
                targets[_IPSILATERAL[ev.description]] = depth * self.ipsilateral
            for ch, d in targets.items():
                gain_mu[ch] *= 1.0 - d * erd
                gain_beta[ch] *= (1.0 - d * erd) * (1.0 + self.ers_gain * d * rebound)

        amp_uv = self.snr * self.background.background_uv
        out = np.zeros((len(self.channels), n))
        mu_band = (profile["mu_hz"] - 1.5, profile["mu_hz"] + 1.5)
        beta_band = (profile["beta_hz"] - 3.0, profile["beta_hz"] + 3.0)
        for ch in _MOTOR_SOURCES:
            ongoing = signals.slow_envelope(n, sf, rng, timescale_s=2.0, spread=0.3)
            mu = signals.narrowband(n, sf, mu_band, rng) * gain_mu[ch]
            beta = signals.narrowband(n, sf, beta_band, rng) * gain_beta[ch]
            share = profile["beta_share"]
            rhythm = ongoing * (mu + share * beta) / np.sqrt(1.0 + share**2)
            pattern = profile["patterns"][ch]
            out += (amp_uv / pattern.max()) * pattern[:, None] * rhythm
        return out
