"""Shared machinery of the synthetic recordings: subject heads, background EEG and the
assembly of MNE ``Raw`` objects with annotations.

Background (thesis 2.4, 2.5.1): spatially correlated 1/f noise from random
cortical sources, an occipital alpha rhythm, 50 Hz line noise (the amplifiers of 2.5.1 and
4.5.1 notch it; we leave it in so that preprocessing has to cope), sensor noise and blink
artefacts on frontal channels. Paradigm classes add their task-related sources on top.
Amplitudes are in microvolts; the ``Raw`` objects hold volts as MNE expects.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import mne
import numpy as np

from eegnets.montage import THESIS_CHANNELS, THESIS_SFREQ_HZ, scalp_positions, template_montage
from eegnets.synthetic import signals

_VOLUME_CONDUCTION_WIDTH_M = 0.045  # neighbouring 10-20 electrodes (~7 cm) share ~30 %


@dataclass(frozen=True)
class Event:
    """One annotation: onset and duration in seconds, its description and extra fields."""

    onset_s: float
    duration_s: float
    description: str
    extras: dict = field(default_factory=dict)


@dataclass
class Background:
    """Amplitudes (µV) and rates of the background activity common to all paradigms."""

    background_uv: float = 10.0
    n_noise_sources: int = 16
    alpha_uv: float = 8.0
    alpha_hz: float = 10.0
    line_uv: float = 5.0
    line_hz: float = 50.0
    sensor_noise_uv: float = 1.0
    blink_rate_hz: float = 0.15
    blink_uv: float = 100.0


class SubjectHead:
    """A subject's volume conduction: per-subject jitter of source positions and weights.

    ``project(pos_m, width_m)`` returns the (n_channels,) weights of a source at ``pos_m``,
    perturbed by this subject's random mixing so that spatial patterns differ across subjects.
    """

    def __init__(self, rng: np.random.Generator, channels: tuple[str, ...],
                 position_jitter_m: float = 0.008, weight_jitter: float = 0.15) -> None:
        self.channel_pos_m = scalp_positions(channels)
        self._rng = rng
        self._position_jitter_m = position_jitter_m
        self._weight_jitter = weight_jitter

    def project(self, pos_m: np.ndarray, width_m: float = _VOLUME_CONDUCTION_WIDTH_M
                ) -> np.ndarray:
        pos = np.atleast_2d(pos_m) + self._rng.normal(0, self._position_jitter_m, (1, 3))
        w = signals.lead_field(pos, self.channel_pos_m, width_m)[:, 0]
        return w * self._rng.lognormal(0.0, self._weight_jitter, w.shape)

    def source_under(self, channel: str, depth: float = 0.9) -> np.ndarray:
        """Position of a cortical source below electrode ``channel`` (``depth`` x radius)."""
        return depth * scalp_positions([channel])[0]


class SyntheticEEG(ABC):
    """Multi-subject, multi-session synthetic recordings as MNE ``Raw`` objects.

    Subclasses define the protocol (``_schedule``), per-subject task parameters
    (``_task_profile``) and the task-related signal (``_task_signal``). Every draw comes
    from ``numpy.random.default_rng([seed, subject(, session)])``, so a recording depends
    only on (seed, subject, session) and on the configuration.

    ``session_drift`` (default 0: none) makes sessions of one subject differ as real
    sessions do (electrodes re-applied, another day): each session draws, from its own
    ``default_rng([seed, subject, session, 1])``, per-channel amplifier gains
    ``lognormal(0, session_drift)`` applied to the whole recording, and the paradigm's
    :meth:`_drift_profile` perturbs the task profile. With 0 nothing extra is drawn, so the
    recordings are bit-identical to those without the option.
    """

    paradigm: str = ""

    def __init__(self, n_subjects: int = 10, n_sessions: int = 5, trials_per_session: int = 30,
                 snr: float = 1.0, sfreq: float = THESIS_SFREQ_HZ, seed: int = 0,
                 background: Background | dict | None = None,
                 session_drift: float = 0.0) -> None:
        if n_subjects < 1 or n_sessions < 1 or trials_per_session < 1:
            raise ValueError("n_subjects, n_sessions and trials_per_session must be >= 1, got "
                             f"{n_subjects}, {n_sessions}, {trials_per_session}")
        if snr < 0:
            raise ValueError(f"snr must be >= 0, got {snr}")
        if session_drift < 0:
            raise ValueError(f"session_drift must be >= 0, got {session_drift}")
        if sfreq < 4 * 24:
            raise ValueError(f"sfreq must be at least 96 Hz for the 8-24 Hz rhythms, got {sfreq}")
        self.n_subjects = n_subjects
        self.n_sessions = n_sessions
        self.trials_per_session = trials_per_session
        self.snr = snr
        self.sfreq = float(sfreq)
        self.seed = seed
        self.session_drift = float(session_drift)
        self.background = (background if isinstance(background, Background)
                           else Background(**(background or {})))
        self.channels = THESIS_CHANNELS

    @property
    def subjects(self) -> list[int]:
        """Subject identifiers, 1-based as in the thesis' tables."""
        return list(range(1, self.n_subjects + 1))

    def load(self, subject: int) -> list[mne.io.BaseRaw]:
        """All sessions of ``subject``, one ``Raw`` per session, in session order."""
        if subject not in self.subjects:
            raise ValueError(f"subject {subject} not in 1..{self.n_subjects}")
        profile_rng = np.random.default_rng([self.seed, subject])
        head = SubjectHead(profile_rng, self.channels)
        profile = self._task_profile(profile_rng, head)
        return [self._session(subject, s, head, profile) for s in range(1, self.n_sessions + 1)]

    def synthesize(self, subject: int, events: Sequence[Event], duration_s: float,
                   rng: np.random.Generator) -> np.ndarray:
        """(n_channels, n) volts of ``subject``'s EEG for ``duration_s`` seconds with the
        task ``events`` (onsets relative to the block's start), as a session of :meth:`load`
        would hold them: the same head and task profile, fresh background draws from ``rng``.

        This is how a simulated user produces EEG online, one block per decision window.
        """
        if subject not in self.subjects:
            raise ValueError(f"subject {subject} not in 1..{self.n_subjects}")
        if duration_s <= 0:
            raise ValueError(f"duration_s must be > 0, got {duration_s}")
        profile_rng = np.random.default_rng([self.seed, subject])
        head = SubjectHead(profile_rng, self.channels)
        profile = self._task_profile(profile_rng, head)
        n = int(round(duration_s * self.sfreq))
        return 1e-6 * (self._background(n, head, rng)
                       + self._task_signal(n, list(events), head, profile, rng))

    def _session(self, subject: int, session: int, head: SubjectHead,
                 profile: dict) -> mne.io.BaseRaw:
        rng = np.random.default_rng([self.seed, subject, session])
        gains = np.ones(len(self.channels))
        if self.session_drift > 0:
            drift_rng = np.random.default_rng([self.seed, subject, session, 1])
            gains = drift_rng.lognormal(0.0, self.session_drift, len(self.channels))
            profile = self._drift_profile(profile, drift_rng)
        events, duration_s = self._schedule(rng)
        n = int(round(duration_s * self.sfreq))
        data_uv = self._background(n, head, rng) + self._task_signal(n, events, head, profile, rng)
        if self.session_drift > 0:
            data_uv *= gains[:, None]
        info = mne.create_info(list(self.channels), self.sfreq, ch_types="eeg")
        info["subject_info"] = {"his_id": f"sub-{subject:02d}"}
        raw = mne.io.RawArray(data_uv * 1e-6, info, verbose="error")
        raw.set_montage(template_montage(), verbose="error")
        raw.set_annotations(mne.Annotations(
            onset=[e.onset_s for e in events], duration=[e.duration_s for e in events],
            description=[e.description for e in events], extras=[e.extras for e in events]))
        return raw

    def _background(self, n: int, head: SubjectHead, rng: np.random.Generator) -> np.ndarray:
        """(n_channels, n) µV: 1/f sources, alpha, line noise, sensor noise and blinks."""
        bg = self.background
        positions = signals.random_scalp_points(bg.n_noise_sources, rng)
        mixing = np.stack([head.project(p) for p in positions], axis=1)
        cortical = mixing @ signals.pink_noise(bg.n_noise_sources, n, rng)
        cortical *= bg.background_uv / cortical.std(axis=1, keepdims=True)

        alpha_w = head.project(head.source_under("O1", 0.85) * 0.5
                               + head.source_under("O2", 0.85) * 0.5, width_m=0.05)
        alpha_hz = bg.alpha_hz + rng.normal(0, 0.3)
        alpha = (signals.narrowband(n, self.sfreq, (alpha_hz - 1.0, alpha_hz + 1.0), rng)
                 * signals.slow_envelope(n, self.sfreq, rng, timescale_s=3.0, spread=0.4))
        t = np.arange(n) / self.sfreq
        line = np.sin(2 * np.pi * bg.line_hz * t + rng.uniform(0, 2 * np.pi))
        line_gain = rng.uniform(0.5, 1.5, len(self.channels))
        sensor = rng.standard_normal((len(self.channels), n)) * bg.sensor_noise_uv
        return (cortical + bg.alpha_uv * alpha_w[:, None] * alpha
                + bg.line_uv * line_gain[:, None] * line + sensor + self._blinks(n, rng))

    def _blinks(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n_channels, n) µV: Poisson-timed 300 ms blinks, largest at Fz, fading backwards."""
        bg = self.background
        out = np.zeros((len(self.channels), n))
        n_blinks = rng.poisson(bg.blink_rate_hz * n / self.sfreq)
        if n_blinks == 0:
            return out
        eye = np.array([0.0, 0.10, -0.01])  # in front of Fpz, below the frontal pole
        weights = signals.lead_field(eye[None], scalp_positions(self.channels), 0.06)[:, 0]
        weights /= weights.max()  # 1 at the most frontal channel (Fz in the thesis montage)
        width = int(0.3 * self.sfreq)
        shape = np.hanning(width)
        for start in rng.integers(0, max(n - width, 1), n_blinks):
            amp = bg.blink_uv * rng.uniform(0.6, 1.5)
            out[:, start:start + width] += weights[:, None] * amp * shape[: n - start]
        return out

    def _drift_profile(self, profile: dict, rng: np.random.Generator) -> dict:
        """The task profile of one session under ``session_drift``; by default unchanged."""
        return profile

    @abstractmethod
    def _task_profile(self, rng: np.random.Generator, head: SubjectHead) -> dict:
        """Per-subject task parameters (latencies, amplitudes, spatial patterns)."""

    @abstractmethod
    def _schedule(self, rng: np.random.Generator) -> tuple[list[Event], float]:
        """Events of one session and its duration in seconds."""

    @abstractmethod
    def _task_signal(self, n: int, events: list[Event], head: SubjectHead, profile: dict,
                     rng: np.random.Generator) -> np.ndarray:
        """(n_channels, n) µV of task-related activity for one session."""
