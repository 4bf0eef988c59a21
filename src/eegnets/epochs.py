"""From recordings to labelled epochs: a ``Paradigm`` says which annotations are which class,
which channels a decoder uses, how to filter and which window around each cue to cut.

Synthetic and real recordings flow through the same code: anything MNE reads as a ``Raw``
with annotations. Every check names the recording and the field at fault, and no epoch is
dropped silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import mne
import numpy as np

from eegnets.preprocessing import BandpassSpec, preprocess_raw


class RecordingSource(Protocol):
    """Anything that lists subjects and loads a subject's recordings as ``Raw`` objects.

    Each ``Raw`` is one session unless the source also has ``session_names(subject)``: the
    session of each ``Raw`` of ``load(subject)``, in the same order (``None``: one session
    per ``Raw``), so that several files of one session form one split unit."""

    @property
    def subjects(self) -> list[int]: ...

    def load(self, subject: int) -> list[mne.io.BaseRaw]: ...


@dataclass(frozen=True)
class Paradigm:
    """What a decoder reads from a recording.

    ``classes``: class names in label order. ``event_map``: annotation description -> class
    name. ``ignore``: descriptions that are not epoched (``fixation``, ``rest`` when the
    decoder has no rest class); any other description in a recording is an error, so that a
    mistyped or unexpected event code cannot silently drop trials. MNE's own ``BAD``/``EDGE``
    segment markers are always ignored. ``picks``: channels in the
    decoder's input order. ``tmin_s``/``tmax_s``: epoch window around each annotation onset.
    ``sfreq``: the rate the decoder expects; a recording at another rate is an error unless
    ``resample`` is true.
    """

    name: str
    classes: Sequence[str]
    event_map: Mapping[str, str]
    picks: Sequence[str]
    tmin_s: float
    tmax_s: float
    band: BandpassSpec
    sfreq: float = 200.0
    resample: bool = False
    ignore: Sequence[str] = ()

    def __post_init__(self) -> None:
        if self.tmax_s <= self.tmin_s:
            raise ValueError(f"paradigm {self.name}: tmax_s ({self.tmax_s}) must exceed "
                             f"tmin_s ({self.tmin_s})")
        stray = sorted(set(self.event_map.values()) - set(self.classes))
        if stray:
            raise ValueError(f"paradigm {self.name}: event_map maps to {stray}, which are not "
                             f"among classes {list(self.classes)}")
        if not self.picks:
            raise ValueError(f"paradigm {self.name}: picks is empty")

    @classmethod
    def from_config(cls, cfg: Mapping) -> Paradigm:
        """Build from a plain mapping (a Hydra ``data.paradigm`` node)."""
        cfg = dict(cfg)
        cfg["band"] = BandpassSpec(**dict(cfg["band"]))
        cfg["classes"] = tuple(cfg["classes"])
        cfg["picks"] = tuple(cfg["picks"])
        cfg["event_map"] = dict(cfg["event_map"])
        cfg["ignore"] = tuple(cfg.get("ignore") or ())
        return cls(**cfg)

    @property
    def n_times(self) -> int:
        """Samples per epoch (MNE includes both ends of the window)."""
        return int(round((self.tmax_s - self.tmin_s) * self.sfreq)) + 1


@dataclass
class SubjectEpochs:
    """All epochs of one subject: ``X`` (n, C, T) in volts, ``y`` (n,) class indices,
    ``session`` (n,) 1-based session of each epoch, in recording order; a session is one
    unit of the ``session`` split and may hold several files. ``session_labels[k - 1]``
    names session ``k`` for messages (its file, or its name and files); empty: "session k".

    For the cross-subject protocol (``evaluation_units``) the epochs of several subjects are
    pooled: ``trial_subject`` (n,) names each epoch's subject and ``subject`` is the one held
    out for testing."""

    X: np.ndarray
    y: np.ndarray
    session: np.ndarray
    ch_names: list[str]
    class_names: list[str]
    sfreq: float
    subject: int
    info: dict = field(default_factory=dict)
    trial_subject: np.ndarray | None = None
    session_labels: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.y)

    def session_label(self, session: int) -> str:
        """The name of 1-based ``session`` in messages and tables."""
        if 1 <= session <= len(self.session_labels):
            return self.session_labels[session - 1]
        return f"session {session}"


def recording_label(raw: mne.io.BaseRaw, fallback: str) -> str:
    """A human name for a recording: its file if it has one, else ``fallback``."""
    files = [f for f in (raw.filenames or []) if f]
    return str(files[0]) if files else fallback


def check_recording(raw: mne.io.BaseRaw, paradigm: Paradigm, label: str) -> mne.io.BaseRaw:
    """Validate channels, sampling rate and finiteness; resample if the paradigm allows."""
    missing = [ch for ch in paradigm.picks if ch not in raw.ch_names]
    if missing:
        raise ValueError(f"{label}: channel(s) {missing} needed by paradigm {paradigm.name!r} "
                         f"are missing; the recording has {raw.ch_names}")
    if not np.isclose(raw.info["sfreq"], paradigm.sfreq):
        if not paradigm.resample:
            raise ValueError(f"{label}: sampling rate {raw.info['sfreq']} Hz, paradigm "
                             f"{paradigm.name!r} expects {paradigm.sfreq} Hz; set "
                             "data.paradigm.resample=true to resample")
        raw = raw.copy().load_data(verbose="error").resample(paradigm.sfreq, verbose="error")
    data = raw.get_data(picks="eeg")
    bad = ~np.isfinite(data)
    if bad.any():
        ch_idx, t_idx = np.argwhere(bad)[0]
        eeg_names = [raw.ch_names[i] for i in mne.pick_types(raw.info, eeg=True)]
        raise ValueError(f"{label}: non-finite sample (NaN/inf) in channel "
                         f"{eeg_names[ch_idx]!r} at {t_idx / raw.info['sfreq']:.3f} s; "
                         "interpolate or drop the channel before decoding")
    return raw


def epochs_from_raw(raw: mne.io.BaseRaw, paradigm: Paradigm, label: str
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Preprocess ``raw`` and cut its labelled epochs: X (n, C, T) volts, y (n,) indices."""
    raw = check_recording(raw, paradigm, label)
    descriptions = sorted(set(raw.annotations.description))
    unknown = [d for d in descriptions if d not in paradigm.event_map
               and d not in paradigm.ignore and not d.upper().startswith(("BAD", "EDGE"))]
    if unknown:
        raise ValueError(f"{label}: annotation(s) {unknown} have no class in the event_map of "
                         f"paradigm {paradigm.name!r} ({dict(paradigm.event_map)}); map them "
                         "or list them in data.paradigm.ignore")
    event_id = {d: i for i, d in enumerate(paradigm.event_map) if d in descriptions}
    if not event_id:
        raise ValueError(f"{label}: none of the annotations {descriptions} is in the event_map "
                         f"of paradigm {paradigm.name!r} ({list(paradigm.event_map)})")
    raw = preprocess_raw(raw, paradigm.band)
    events, _ = mne.events_from_annotations(raw, event_id=event_id, verbose="error")
    epochs = mne.Epochs(raw, events, event_id=event_id, tmin=paradigm.tmin_s,
                        tmax=paradigm.tmax_s, baseline=None, picks=list(paradigm.picks),
                        preload=True, reject_by_annotation=False, verbose="error")
    if len(epochs) != len(events):
        lost = [f"{events[i, 0] / raw.info['sfreq']:.2f} s" for i, log in
                enumerate(epochs.drop_log) if log]
        raise ValueError(f"{label}: {len(lost)} epoch(s) at {lost} do not fit in the recording "
                         f"for the window [{paradigm.tmin_s}, {paradigm.tmax_s}] s")
    code_to_class = {code: paradigm.classes.index(paradigm.event_map[d])
                     for d, code in event_id.items()}
    y = np.array([code_to_class[c] for c in epochs.events[:, 2]], dtype=np.int64)
    return epochs.get_data(copy=False).astype(np.float32), y


def _session_names(source: RecordingSource, subject: int, n_raws: int) -> list[str] | None:
    """The session of each of the ``n_raws`` recordings, if ``source`` groups them."""
    names = getattr(source, "session_names", None)
    names = names(subject) if callable(names) else None
    if names is not None and len(names) != n_raws:
        raise ValueError(f"subject {subject}: the source names {len(names)} sessions for "
                         f"{n_raws} recordings")
    return None if names is None else [str(n) for n in names]


def load_subject_epochs(source: RecordingSource, subject: int,
                        paradigm: Paradigm) -> SubjectEpochs:
    """Load, check, preprocess and epoch every recording of ``subject``; recordings the
    source puts in one session (``RecordingSource``) share a session number."""
    raws = source.load(subject)
    names = _session_names(source, subject, len(raws))
    xs, ys, sessions = [], [], []
    files: dict[str, list[str]] = {}  # session name -> its recordings, in recording order
    for index, raw in enumerate(raws, start=1):
        label = recording_label(raw, f"subject {subject} session {index}")
        x, y = epochs_from_raw(raw, paradigm, label)
        key = names[index - 1] if names else str(index)
        files.setdefault(key, []).append(recording_label(raw, f"session {key}"))
        xs.append(x)
        ys.append(y)
        sessions.append(np.full(len(y), list(files).index(key) + 1))
    y = np.concatenate(ys)
    absent = [c for i, c in enumerate(paradigm.classes) if not np.any(y == i)]
    if absent:
        raise ValueError(f"subject {subject}: no epochs of class(es) {absent} in any session")
    labels = [paths[0] if len(paths) == 1 else
              f"session {key} ({', '.join(Path(p).name for p in paths)})"
              for key, paths in files.items()]
    return SubjectEpochs(X=np.concatenate(xs), y=y, session=np.concatenate(sessions),
                         ch_names=list(paradigm.picks), class_names=list(paradigm.classes),
                         sfreq=paradigm.sfreq, subject=subject, session_labels=labels)


def evaluation_units(epochs: Sequence[SubjectEpochs], protocol: str) -> list[SubjectEpochs]:
    """What each evaluation fold is drawn from: each subject's own epochs (within-subject
    protocols), or for ``loso`` all subjects' epochs pooled, once per held-out subject (the
    arrays are shared, not copied)."""
    if protocol != "loso":
        return list(epochs)
    subjects = [e.subject for e in epochs]
    if len(set(subjects)) != len(subjects) or len(subjects) < 2:
        raise ValueError(f"protocol 'loso' needs at least 2 distinct subjects, got {subjects}")
    first = epochs[0]
    for e in epochs[1:]:
        if (e.ch_names, e.class_names, e.sfreq, e.X.shape[1:]) != (
                first.ch_names, first.class_names, first.sfreq, first.X.shape[1:]):
            raise ValueError(f"subjects {first.subject} and {e.subject} differ in channels, "
                             "classes, sampling rate or epoch length; they cannot be pooled")
    X, y = np.concatenate([e.X for e in epochs]), np.concatenate([e.y for e in epochs])
    session = np.concatenate([e.session for e in epochs])
    trial_subject = np.concatenate([np.full(len(e), e.subject) for e in epochs])
    return [SubjectEpochs(X=X, y=y, session=session, ch_names=first.ch_names,
                          class_names=first.class_names, sfreq=first.sfreq, subject=s,
                          trial_subject=trial_subject) for s in subjects]
