"""Real recordings on disk, in any format MNE reads (EDF/BDF, GDF, FIF, BrainVision, EEGLAB
``.set``), described by a dataset description in ``configs/data/``.

A description says where each subject's files are (a path pattern with ``{subject}`` and
``{run}`` fields), how annotation codes become event names, per run when a dataset reuses a
code (PhysioNet EEGMMIDB: ``T1`` is the left fist in runs 4/8/12 but both fists in runs
6/10/14), how channel labels map to 10-20 names (``C3..`` -> ``C3``, ``EEG-0`` -> ``FC3``)
and which channels are not EEG (EOG channels must stay out of the common average reference).
Each file is one unit of the ``session`` split protocol unless ``sessions`` groups files into
sessions: a unit must hold every scored class, and EEGMMIDB records left/right and feet in
separate files, so its description pairs each left/right run with the feet run recorded
next to it (``splits.check_units``). The paradigm (``epochs.Paradigm``)
then maps event names to classes, picks channels and resamples, as for synthetic data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import mne
import numpy as np
import scipy.io

from eegnets.montage import template_montage

_ALL_RUNS = "*"


def standard_channel_names(names: Sequence[str], aliases: Mapping[str, str] | None = None,
                           strip: str = "") -> dict[str, str]:
    """Map recorded channel labels to 10-20 names: explicit ``aliases`` first, otherwise the
    label with the characters in ``strip`` removed and its case matched to MNE's 10-20
    template (``Fc5.`` -> ``FC5``). Labels that match nothing are kept as they are."""
    template = {n.lower(): n for n in template_montage().ch_names}
    out = {}
    for name in names:
        if aliases and name in aliases:
            out[name] = aliases[name]
            continue
        clean = name.strip(strip) if strip else name
        out[name] = template.get(clean.lower(), clean)
    return out


def _relabel_from_file(raw: mne.io.BaseRaw, path: Path, placeholder: str,
                       names: Mapping[int, str], label: str) -> None:
    """Replace the ``placeholder`` annotations of ``raw``, in order, by the class names of the
    labels in ``path`` (``.mat`` with a ``classlabel`` array, ``.npy`` or a text file)."""
    if path.suffix == ".mat":
        mat = scipy.io.loadmat(path)
        if "classlabel" not in mat:
            raise ValueError(f"{path}: no 'classlabel' array (keys: {sorted(mat)})")
        labels = np.ravel(mat["classlabel"])
    elif path.suffix == ".npy":
        labels = np.ravel(np.load(path))
    else:
        labels = np.loadtxt(path, dtype=int, ndmin=1)
    idx = np.flatnonzero(raw.annotations.description == placeholder)
    if len(idx) != len(labels):
        raise ValueError(f"{label}: {len(idx)} {placeholder!r} events but {len(labels)} labels "
                         f"in {path}")
    unknown = sorted({int(v) for v in labels} - set(names))
    if unknown:
        raise ValueError(f"{path}: label value(s) {unknown} not in label_names {dict(names)}")
    descriptions = raw.annotations.description.copy()
    descriptions[idx] = [names[int(v)] for v in labels]
    raw.set_annotations(mne.Annotations(raw.annotations.onset, raw.annotations.duration,
                                        descriptions, orig_time=raw.annotations.orig_time))


def session_of_run(runs: Sequence[int | str],
                   sessions: Mapping[str, Sequence[int | str]]) -> dict[str, str]:
    """Run (as a string) -> session name, for the runs in ``runs``; a run in two sessions or
    in none is an error naming it."""
    session_of: dict[str, str] = {}
    for name, members in sessions.items():
        for run in members:
            if str(run) in session_of:
                raise ValueError(f"data.source.sessions: run {run} is in sessions "
                                 f"{session_of[str(run)]!r} and {name!r}; give it one")
            session_of[str(run)] = str(name)
    alone = [r for r in runs if str(r) not in session_of]
    if alone:
        raise ValueError(f"data.source.sessions puts run(s) {alone} of data.source.runs "
                         f"{list(runs)} in no session ({dict(sessions)}); add them to one, "
                         "or set data.source.sessions=null for one session per file")
    return {str(r): session_of[str(r)] for r in runs}


class RecordingFileSet:
    """The files of a recording source: ``root``, a ``pattern`` with ``{subject}`` and
    ``{run}`` fields, the ``runs`` (one file each), the subjects, event renaming and the
    grouping of files into sessions. Subclasses read one file (``_read``).
    """

    def __init__(self, root: str | Path, pattern: str, runs: Sequence[int | str],
                 n_subjects: int | None, subject_ids: Sequence[int] | None,
                 events: Mapping[str, Mapping[str, str]] | None,
                 sessions: Mapping[str, Sequence[int | str]] | None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f"data root {self.root} is not a folder; pass the dataset's "
                                    "folder as data.root=PATH")
        if (n_subjects is None) == (subject_ids is None):
            raise ValueError("give exactly one of n_subjects and subject_ids")
        if not runs:
            raise ValueError("runs is empty: name at least one run (file) per subject")
        self.pattern = pattern
        self.runs = list(runs)
        self._subjects = (list(range(1, n_subjects + 1)) if n_subjects is not None
                          else [int(s) for s in subject_ids])
        self.events = {str(k): dict(v) for k, v in (events or {}).items()}
        self._session_of = session_of_run(self.runs, sessions) if sessions else None

    @property
    def subjects(self) -> list[int]:
        return list(self._subjects)

    def session_names(self, subject: int) -> list[str] | None:
        """The session of each file of ``load(subject)``, in order; ``None`` without
        ``sessions`` (one session per file)."""
        if self._session_of is None:
            return None
        return [self._session_of[str(run)] for run in self.runs]

    def path(self, subject: int, run: int | str) -> Path:
        return self.root / self.pattern.format(subject=subject, run=run)

    def load(self, subject: int) -> list[mne.io.BaseRaw]:
        """One ``Raw`` per run of ``subject``."""
        if subject not in self._subjects:
            raise ValueError(f"subject {subject} is not among {self._subjects[:5]}...")
        return [self._read(subject, run) for run in self.runs]

    def existing_path(self, subject: int, run: int | str) -> Path:
        """The file of ``subject``'s ``run``; a missing one is an error naming the pattern."""
        path = self.path(subject, run)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file (subject {subject}, run {run}, "
                                    f"pattern {self.pattern!r} under data.root {self.root})")
        return path

    def rename_events(self, raw: mne.io.BaseRaw, run: int | str) -> None:
        """Rename ``raw``'s annotations by ``events`` (``"*"`` for every run), in place."""
        rename = {**self.events.get(_ALL_RUNS, {}), **self.events.get(str(run), {})}
        if rename:
            ann = raw.annotations
            raw.set_annotations(mne.Annotations(
                ann.onset, ann.duration, [rename.get(d, d) for d in ann.description],
                orig_time=ann.orig_time))

    def _read(self, subject: int, run: int | str) -> mne.io.BaseRaw:
        raise NotImplementedError


class RecordingFiles(RecordingFileSet):
    """Subjects' recordings in files under ``root``.

    ``pattern``: path of one file relative to ``root`` with ``{subject}`` and ``{run}``
    fields (format specs allowed: ``S{subject:03d}/S{subject:03d}R{run:02d}.edf``).
    ``runs``: the run values, one file each (ints or strings such as ``T``/``E``).
    ``events``: run -> {annotation code: event name}; the key ``"*"`` applies to every run;
    codes not listed keep their name. ``channel_aliases``/``strip_channel_chars``: see
    ``standard_channel_names``. ``channel_types``: e.g. ``{"EOG-left": "eog"}``.
    ``labels``: for files whose cues carry no class (BCI Competition IV 2a evaluation
    sessions), ``{"pattern": ..., "placeholder": "783", "names": {1: "left", ...},
    "runs": ["E"]}`` reads the true labels from a file per subject and run.
    ``sessions``: session name -> its runs (``{"1": [4, 6], "2": [8, 10]}``); the files of
    one session form one unit of the ``session`` split. ``runs`` selects the files read and
    ``sessions`` groups them: each run must be in exactly one session, and runs of a session
    that ``runs`` leaves out are not read. ``None``: every file is its own session.
    """

    def __init__(self, root: str | Path, pattern: str, runs: Sequence[int | str],
                 n_subjects: int | None = None, subject_ids: Sequence[int] | None = None,
                 events: Mapping[str, Mapping[str, str]] | None = None,
                 channel_aliases: Mapping[str, str] | None = None,
                 strip_channel_chars: str = "", channel_types: Mapping[str, str] | None = None,
                 labels: Mapping | None = None,
                 sessions: Mapping[str, Sequence[int | str]] | None = None) -> None:
        super().__init__(root, pattern, runs, n_subjects, subject_ids, events, sessions)
        self.channel_aliases = dict(channel_aliases or {})
        self.strip_channel_chars = strip_channel_chars
        self.channel_types = dict(channel_types or {})
        self.labels = dict(labels) if labels else None

    def _read(self, subject: int, run: int | str) -> mne.io.BaseRaw:
        path = self.existing_path(subject, run)
        raw = mne.io.read_raw(path, preload=True, verbose="error")
        unknown = sorted(set(self.channel_types) - set(raw.ch_names))
        if unknown:
            raise ValueError(f"{path}: channel_types names channel(s) {unknown} that the file "
                             f"does not have; it has {raw.ch_names}")
        raw.set_channel_types(self.channel_types, verbose="error")
        raw.rename_channels(standard_channel_names(raw.ch_names, self.channel_aliases,
                                                   self.strip_channel_chars))
        self.rename_events(raw, run)
        if self.labels and str(run) in {str(r) for r in self.labels.get("runs", self.runs)}:
            labels_path = self.root / self.labels["pattern"].format(subject=subject, run=run)
            if not labels_path.is_file():
                raise FileNotFoundError(f"{labels_path}: labels file for {path} is missing")
            _relabel_from_file(raw, labels_path, str(self.labels["placeholder"]),
                               {int(k): v for k, v in self.labels["names"].items()}, str(path))
        return raw


class MoabbRecordings:
    """A MOABB dataset (``moabb.datasets``) as a recording source: each session x run of a
    subject is one ``Raw``, its stim-channel events turned into annotations named by the
    dataset's ``event_id``, so the thesis' paradigms and splits apply unchanged.

    ``dataset``: a MOABB dataset class name (``"BNCI2014_001"``) or instance. MOABB reads
    from its data folder and fetches files it does not find there; on a machine without
    network access only data already on disk can be used, and a failed fetch is reported
    with the subject and dataset. ``channel_aliases``/``strip_channel_chars`` as for files.
    Requires ``pip install moabb`` (not a dependency of this project).
    """

    def __init__(self, dataset: str | object, subject_ids: Sequence[int] | None = None,
                 channel_aliases: Mapping[str, str] | None = None,
                 strip_channel_chars: str = "") -> None:
        if isinstance(dataset, str):
            try:
                import moabb.datasets
            except ImportError as err:
                raise ImportError("data source MoabbRecordings needs MOABB: pip install "
                                  "moabb") from err
            if not hasattr(moabb.datasets, dataset):
                raise ValueError(f"moabb.datasets has no dataset {dataset!r}")
            dataset = getattr(moabb.datasets, dataset)()
        self.dataset = dataset
        self._subjects = [int(s) for s in (subject_ids or dataset.subject_list)]
        self.channel_aliases = dict(channel_aliases or {})
        self.strip_channel_chars = strip_channel_chars

    @property
    def subjects(self) -> list[int]:
        return list(self._subjects)

    def load(self, subject: int) -> list[mne.io.BaseRaw]:
        name = type(self.dataset).__name__
        if subject not in self._subjects:
            raise ValueError(f"subject {subject} is not among {name}'s {self._subjects[:5]}...")
        try:
            sessions = self.dataset.get_data(subjects=[subject])[subject]
        except Exception as err:  # MOABB raises whatever its fetcher raises
            raise RuntimeError(f"MOABB could not load subject {subject} of {name} (are its "
                               f"files in MOABB's data folder?): {err}") from err
        codes = {int(v): k for k, v in self.dataset.event_id.items()}
        raws = []
        for session in sessions.values():
            for raw in session.values():
                raw = raw.copy().load_data(verbose="error")
                stim = mne.pick_types(raw.info, stim=True)
                if len(stim):
                    events = mne.find_events(raw, stim_channel=raw.ch_names[stim[0]],
                                             shortest_event=1, verbose="error")
                    raw.set_annotations(mne.annotations_from_events(
                        events, raw.info["sfreq"], event_desc=codes,
                        first_samp=raw.first_samp, verbose="error"))
                    raw.drop_channels([raw.ch_names[i] for i in stim])
                raw.rename_channels(standard_channel_names(
                    raw.ch_names, self.channel_aliases, self.strip_channel_chars))
                raws.append(raw)
        return raws
