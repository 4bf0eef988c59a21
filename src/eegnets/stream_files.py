"""Recordings made with Lab Streaming Layer (LSL), read into the same ``mne.io.Raw`` +
annotations path as every other recording (``eegnets.epochs``).

Two file kinds arrive from LSL set-ups:

- **XDF** (LabRecorder), read with ``pyxdf``: one EEG stream (picked by name, or the one stream
  of type ``EEG``), its channel labels, types and units from the stream's ``desc/channels``,
  and a marker stream whose string markers become annotations.
- **CSV exports** with a timestamp column, channel columns and a marker column (consumer
  headsets: muselsl writes ``timestamps,TP9,AF7,AF8,TP10,Right AUX`` and ``Marker0``).

The sampling rate is never taken on trust. A least-squares line through the timestamps
(sample index -> seconds) gives the measured rate; it must lie within ``rate_tolerance``
(relative) of the nominal rate, and no timestamp may lie more than ``max_jitter_s`` from the
line: LSL's clock jitter stays bounded, whereas missing samples or a clock jump shift every
later timestamp, so a gap longer than about twice ``max_jitter_s`` is an error naming the
stream (or file) and where the gap is. The ``Raw`` carries the nominal rate; markers are
placed at their sample on the measured clock, so a small clock drift does not move them
against the signal. Values become volts; channels with 10-20 names get MNE's template
positions (``eegnets.montage``).

``StreamRecordings`` is a ``RecordingSource`` (``eegnets.epochs``) over a folder of such files,
described like ``eegnets.recordings.RecordingFiles`` (a ``{subject}``/``{run}`` pattern).
"""

from __future__ import annotations

import csv
import inspect
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import mne
import numpy as np

from eegnets.montage import template_montage
from eegnets.recordings import RecordingFileSet, standard_channel_names

log = logging.getLogger(__name__)

_VOLTS_PER_UNIT = {"v": 1.0, "volt": 1.0, "volts": 1.0,
                   "mv": 1e-3, "millivolt": 1e-3, "millivolts": 1e-3,
                   "uv": 1e-6, "\u00b5v": 1e-6, "\u03bcv": 1e-6, "microvolt": 1e-6,
                   "microvolts": 1e-6, "nv": 1e-9, "nanovolt": 1e-9, "nanovolts": 1e-9}
_VOLTAGE_TYPES = ("eeg", "eog", "ecg", "emg")
_MNE_TYPES = {"eeg": "eeg", "eog": "eog", "ecg": "ecg", "emg": "emg", "misc": "misc",
              "stim": "stim", "trigger": "stim", "resp": "resp"}


def volts_per_unit(unit: str, label: str) -> float:
    """Scale factor from ``unit`` (``uV``/``µV``/``microvolts``, ``mV``, ``V``, ``nV``) to
    volts; ``label`` names the channel in the error for any other unit."""
    key = unit.strip().lower()
    if key not in _VOLTS_PER_UNIT:
        raise ValueError(f"{label}: unit {unit!r} is not a voltage unit (known: uV, µV, "
                         "microvolts, mV, V, nV); pass unit=... if the stream's is wrong")
    return _VOLTS_PER_UNIT[key]


def sample_clock(timestamps: np.ndarray, nominal_sfreq: float | None, label: str,
                 rate_tolerance: float = 0.01, max_jitter_s: float = 0.05
                 ) -> tuple[float, float]:
    """Check a regularly sampled stream's timestamps (seconds, one per sample).

    Parameters
    ----------
    timestamps : ndarray, shape (n_samples,)
        Time of each sample in seconds.
    nominal_sfreq : float or None
        The rate the device declares (Hz); ``None`` skips the comparison.
    label : str
        The stream or file named in errors.
    rate_tolerance : float
        Largest allowed relative difference between measured and nominal rate.
    max_jitter_s : float
        Largest allowed distance of a timestamp from the fitted regular clock (seconds).

    Returns
    -------
    t0_s, sfreq_hz : float
        Time of sample 0 and the measured rate, from the least-squares line.
    """
    t = np.asarray(timestamps, dtype=np.float64)
    if t.size < 2:
        raise ValueError(f"{label}: {t.size} sample(s); a recording needs at least 2")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{label}: non-finite timestamp at sample "
                         f"{int(np.flatnonzero(~np.isfinite(t))[0])}")
    idx = np.arange(t.size, dtype=np.float64)
    period_s, t0_s = np.polyfit(idx, t - t[0], 1)
    t0_s += t[0]
    if period_s <= 0:
        raise ValueError(f"{label}: timestamps do not increase over the recording")
    sfreq = 1.0 / period_s
    resid = t - (t0_s + period_s * idx)
    worst = int(np.argmax(np.abs(resid)))
    if abs(resid[worst]) > max_jitter_s:
        gap = int(np.argmax(np.diff(t)))
        raise ValueError(
            f"{label}: timestamps are not a regular clock: sample {worst} lies "
            f"{resid[worst]:+.3f} s from a {sfreq:.3f} Hz line (max_jitter_s={max_jitter_s}); "
            f"samples are missing or the clock jumped (largest interval "
            f"{t[gap + 1] - t[gap]:.4f} s after sample {gap}, {t[gap] - t[0]:.3f} s in)")
    if nominal_sfreq is not None and abs(sfreq / nominal_sfreq - 1.0) > rate_tolerance:
        raise ValueError(f"{label}: timestamps give {sfreq:.3f} Hz but the nominal rate is "
                         f"{nominal_sfreq:g} Hz (more than rate_tolerance={rate_tolerance:g} "
                         "apart): wrong nominal rate or dropped samples")
    return float(t0_s), float(sfreq)


def _marker_annotations(times_s: np.ndarray, names: Sequence[str], t0_s: float,
                        measured_sfreq: float, sfreq: float, n_samples: int, label: str,
                        drop_outside_markers: bool) -> mne.Annotations:
    """Annotations at each marker's sample on the measured clock, in seconds of a ``Raw``
    at ``sfreq`` whose first sample is at ``t0_s``."""
    times_s = np.asarray(times_s, dtype=np.float64)
    onset_samples = (times_s - t0_s) * measured_sfreq
    inside = (onset_samples > -0.5) & (onset_samples < n_samples - 0.5)
    if not inside.all():
        out = [f"{names[i]!r} at {onset_samples[i] / measured_sfreq:+.3f} s"
               for i in np.flatnonzero(~inside)]
        msg = (f"{label}: {len(out)} marker(s) outside the EEG recording (0 to "
               f"{(n_samples - 1) / measured_sfreq:.3f} s): {out[:5]}")
        if not drop_outside_markers:
            raise ValueError(msg + "; pass drop_outside_markers=true to drop them")
        log.warning("%s; dropped", msg)
    keep = np.flatnonzero(inside)
    return mne.Annotations(onset=np.round(onset_samples[keep]) / sfreq,
                           duration=np.zeros(len(keep)),
                           description=[names[i] for i in keep])


def _build_raw(data_v: np.ndarray, labels: Sequence[str], types: Sequence[str], sfreq: float,
               annotations: mne.Annotations, path: Path,
               channel_aliases: Mapping[str, str] | None, strip_channel_chars: str
               ) -> mne.io.RawArray:
    """``RawArray`` (volts) with 10-20 names, template positions and ``path`` as its file."""
    names = standard_channel_names(labels, channel_aliases, strip_channel_chars)
    new = [names[n] for n in labels]
    dup = sorted({n for n in new if new.count(n) > 1})
    if dup:
        raise ValueError(f"{path}: channel name(s) {dup} occur more than once")
    info = mne.create_info(new, sfreq, list(types))
    raw = mne.io.RawArray(data_v, info, verbose="error")
    montage = template_montage()
    if set(montage.ch_names) & {n for n, t in zip(new, types, strict=True) if t == "eeg"}:
        raw.set_montage(montage, on_missing="ignore", verbose="error")
    raw.set_annotations(annotations)
    raw.filenames = [path]
    return raw


def _channel_types(labels: Sequence[str], stream_types: Sequence[str],
                   overrides: Mapping[str, str] | None, path: Path) -> list[str]:
    """MNE type per channel: ``overrides`` by label, else the stream's type (EEG if none;
    AUX, ACC and other non-MNE types become ``misc``)."""
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(labels))
    if unknown:
        raise ValueError(f"{path}: channel_types names channel(s) {unknown} that the "
                         f"recording does not have; it has {list(labels)}")
    return [overrides.get(lab) or _MNE_TYPES.get(st.strip().lower() or "eeg", "misc")
            for lab, st in zip(labels, stream_types, strict=True)]


def _scales(labels: Sequence[str], types: Sequence[str], units: Sequence[str | None],
            unit: str | None, where: str) -> np.ndarray:
    """Volts per stored unit for each voltage channel (1 for misc/stim channels)."""
    out = np.ones(len(labels))
    for i, (lab, typ, u) in enumerate(zip(labels, types, units, strict=True)):
        if typ not in _VOLTAGE_TYPES:
            continue
        u = unit if unit is not None else u
        if not u:
            raise ValueError(f"{where}, channel {lab!r}: no unit given; pass unit=uV (or mV, "
                             "V) for the stream's values")
        out[i] = volts_per_unit(u, f"{where}, channel {lab!r}")
    return out


def _describe(streams: Sequence[dict]) -> str:
    return ", ".join(f"{_info(s, 'name')!r} (type {_info(s, 'type')!r}, "
                     f"{_info(s, 'channel_count')} ch, {_info(s, 'nominal_srate')} Hz)"
                     for s in streams)


def _info(stream: dict, key: str) -> str:
    value = stream["info"].get(key) or [""]
    return str(value[0]) if isinstance(value, list) else str(value)


def _pick_stream(streams: Sequence[dict], name: str | None, kind: str, option: str,
                 path: Path, accept: Callable[[dict], bool], required: bool) -> dict | None:
    """The stream called ``name``, else the one stream that ``accept`` matches (none: ``None``
    unless ``required``); errors list the file's streams and name ``option``."""
    found = ([s for s in streams if _info(s, "name") == name] if name is not None
             else [s for s in streams if accept(s)])
    what = f"named {name!r}" if name is not None else f"of type {kind!r}"
    if len(found) == 1:
        return found[0]
    if not found and name is None and not required:
        return None
    problem = "no stream" if not found else f"{len(found)} streams"
    raise ValueError(f"{path}: {problem} {what}; the file has {_describe(streams) or 'none'}"
                     f"; name the one to use with {option}=NAME")


def _channel_desc(stream: dict) -> list[dict]:
    desc = (stream["info"].get("desc") or [None])[0]
    if not isinstance(desc, dict):
        return []
    channels = (desc.get("channels") or [None])[0]
    if not isinstance(channels, dict):
        return []
    return [c if isinstance(c, dict) else {} for c in channels.get("channel") or []]


def read_xdf(path: str | Path, eeg_stream: str | None = None,
             marker_stream: str | None = None, unit: str | None = None,
             channel_names: Sequence[str] | None = None,
             channel_types: Mapping[str, str] | None = None,
             channel_aliases: Mapping[str, str] | None = None, strip_channel_chars: str = "",
             rate_tolerance: float = 0.01, max_jitter_s: float = 0.05,
             drop_outside_markers: bool = False) -> mne.io.RawArray:
    """Read an XDF file's EEG stream and markers as a ``Raw`` in volts with annotations.

    Parameters
    ----------
    path : str or Path
        The ``.xdf`` (or ``.xdfz``) file.
    eeg_stream, marker_stream : str, optional
        Stream names; by default the one stream of type ``EEG`` and the one of type
        ``Markers`` (or with string samples). No marker stream: a ``Raw`` without annotations.
    unit : str, optional
        Unit of every voltage channel, overriding the stream's ``desc/channels`` units.
    channel_names : sequence of str, optional
        Labels for streams whose header has none.
    channel_types : mapping, optional
        Label -> MNE type (``{"Right AUX": "misc"}``), overriding the stream's types.
    channel_aliases, strip_channel_chars
        As for ``eegnets.recordings.standard_channel_names``.
    rate_tolerance, max_jitter_s : float
        Timing checks of ``sample_clock``.
    drop_outside_markers : bool
        Drop (with a warning) markers outside the EEG recording instead of raising.

    Returns
    -------
    mne.io.RawArray
        Nominal-rate ``Raw``; annotations at the markers' samples.
    """
    import pyxdf

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such XDF file")
    # raw timestamps: sample_clock checks them and fits the regular clock itself
    streams, _ = pyxdf.load_xdf(str(path), dejitter_timestamps=False, verbose=False)
    eeg = _pick_stream(streams, eeg_stream, "EEG", "eeg_stream", path,
                       lambda s: _info(s, "type").lower() == "eeg", required=True)
    name = _info(eeg, "name")
    where = f"{path}, stream {name!r}"
    if _info(eeg, "channel_format") == "string":
        raise ValueError(f"{where}: string samples; an EEG stream must be numeric")
    nominal = float(_info(eeg, "nominal_srate") or 0.0)
    if nominal <= 0:
        raise ValueError(f"{where}: nominal rate {nominal} Hz (irregular stream); EEG needs "
                         "a regular rate")
    data = np.asarray(eeg["time_series"], dtype=np.float64).T        # (C, N)
    n_ch = data.shape[0] if data.size else int(_info(eeg, "channel_count"))
    desc = _channel_desc(eeg)
    labels = list(channel_names) if channel_names is not None else [
        (c.get("label") or [""])[0] for c in desc]
    if len(labels) != n_ch or not all(labels):
        raise ValueError(f"{where}: {n_ch} channels but labels {labels} in desc/channels; "
                         "pass channel_names=[...]")
    t0, measured = sample_clock(eeg["time_stamps"], nominal, where, rate_tolerance,
                                max_jitter_s)
    by_label = {(c.get("label") or [""])[0]: c for c in desc}

    def field(lab: str, key: str) -> str:
        return (by_label.get(lab, {}).get(key) or [""])[0] or ""

    types = _channel_types(labels, [field(lab, "type") for lab in labels], channel_types, path)
    scale = _scales(labels, types, [field(lab, "unit") for lab in labels], unit, where)
    onsets, names = np.zeros(0), []
    markers = _pick_stream(
        [s for s in streams if s is not eeg], marker_stream, "Markers", "marker_stream", path,
        lambda s: _info(s, "type").lower() == "markers"
        or _info(s, "channel_format") == "string", required=marker_stream is not None)
    if markers is not None:
        values = [("/".join(str(v) for v in row if str(v)) if _info(markers, "channel_format")
                   == "string" else "/".join(f"{v:g}" for v in row))
                  for row in markers["time_series"]]
        keep = [i for i, v in enumerate(values) if v]
        onsets = np.asarray(markers["time_stamps"], dtype=np.float64)[keep]
        names = [values[i] for i in keep]
    ann = _marker_annotations(onsets, names, t0, measured, nominal, data.shape[1],
                              f"{path}, marker stream {_info(markers, 'name')!r}"
                              if markers is not None else where, drop_outside_markers)
    return _build_raw(data * scale[:, None], labels, types, nominal, ann, path,
                      channel_aliases, strip_channel_chars)


def _column(rows: Sequence[Sequence[str]], lines: Sequence[int], j: int, name: str,
            path: Path) -> np.ndarray:
    """Column ``j`` as floats; an error names the column, the line and the value."""
    cells = [r[j] for r in rows]
    try:
        return np.asarray(cells, dtype=np.float64)
    except ValueError:
        for cell, line in zip(cells, lines, strict=True):
            try:
                float(cell)
            except ValueError:
                raise ValueError(f"{path}, line {line}, column {name!r}: {cell!r} is not a "
                                 "number") from None
        raise


def read_lsl_csv(path: str | Path, time_column: str = "timestamps",
                 channels: Sequence[str] | None = None, marker_column: str | None = "Marker0",
                 no_event: Sequence[str] = ("",), sfreq: float | None = None,
                 unit: str = "uV", channel_types: Mapping[str, str] | None = None,
                 channel_aliases: Mapping[str, str] | None = None,
                 strip_channel_chars: str = "", rate_tolerance: float = 0.01,
                 max_jitter_s: float = 0.05, delimiter: str = ",",
                 drop_outside_markers: bool = False) -> mne.io.RawArray:
    """Read a CSV export of an LSL recording (one row per sample) as a ``Raw`` in volts.

    Parameters
    ----------
    path : str or Path
        The file; the first line names the columns.
    time_column : str
        Column of sample times in seconds (LSL or Unix clock).
    channels : sequence of str, optional
        Signal columns in order; default every column but the time and marker columns.
    marker_column : str or None
        Column of event markers (``None``: the file has none); a cell in ``no_event``
        (default: empty) is no event, any other value an annotation at that sample.
    sfreq : float, optional
        The device's nominal rate (Muse: 256 Hz), checked against the timestamps and used
        as the ``Raw``'s rate; default: the rate the timestamps give.
    unit : str
        Unit of the voltage channels (``uV``, ``mV``, ``V``).
    channel_types, channel_aliases, strip_channel_chars, rate_tolerance, max_jitter_s,
    drop_outside_markers
        As for ``read_xdf``.
    delimiter : str
        Field separator.

    Returns
    -------
    mne.io.RawArray
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such CSV file")
    with path.open(newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f, delimiter=delimiter)
        header = [h.strip() for h in next(reader, [])]
        rows, lines = [], []
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            if len(row) != len(header):
                raise ValueError(f"{path}, line {reader.line_num}: {len(row)} fields, the "
                                 f"header has {len(header)}")
            rows.append(row)
            lines.append(reader.line_num)
    if not header:
        raise ValueError(f"{path}: empty file; the first line must name the columns")
    special = [time_column] + ([marker_column] if marker_column is not None else [])
    channels = list(channels) if channels is not None else [
        h for h in header if h not in special]
    for col, role in [(time_column, "time_column"), *[(c, "channels") for c in channels],
                      *([(marker_column, "marker_column")] if marker_column else [])]:
        if col not in header:
            raise ValueError(f"{path}: no column {col!r} ({role}); the header has {header}")
    if not channels:
        raise ValueError(f"{path}: no signal columns besides {special}")
    if not rows:
        raise ValueError(f"{path}: no samples below the header")
    t = _column(rows, lines, header.index(time_column), time_column, path)
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0])
        raise ValueError(f"{path}, column {time_column!r}: timestamps must increase, but line "
                         f"{lines[i + 1]} ({t[i + 1]!r}) is not after line {lines[i]} "
                         f"({t[i]!r})")
    data = np.stack([_column(rows, lines, header.index(c), c, path) for c in channels])
    t0, measured = sample_clock(t, sfreq, f"{path}, column {time_column!r}", rate_tolerance,
                                max_jitter_s)
    rate = sfreq if sfreq is not None else measured
    types = _channel_types(channels, [""] * len(channels), channel_types, path)
    scale = _scales(channels, types, [unit] * len(channels), None, str(path))
    onsets, names = np.zeros(0), []
    if marker_column is not None:
        j = header.index(marker_column)
        empty = {str(v) for v in no_event}
        hits = [i for i, r in enumerate(rows) if r[j].strip() not in empty]
        onsets, names = t[hits], [rows[i][j].strip() for i in hits]
    ann = _marker_annotations(onsets, names, t0, measured, rate, len(t),
                              f"{path}, column {marker_column!r}", drop_outside_markers)
    return _build_raw(data * scale[:, None], channels, types, rate, ann, path,
                      channel_aliases, strip_channel_chars)


_READERS: dict[str, Callable[..., mne.io.RawArray]] = {
    ".xdf": read_xdf, ".xdfz": read_xdf, ".csv": read_lsl_csv}


class StreamRecordings(RecordingFileSet):
    """Subjects' LSL recordings (XDF or CSV exports) in files under ``root``: a
    ``RecordingSource`` like ``eegnets.recordings.RecordingFiles``.

    Parameters
    ----------
    root : str or Path
        The folder holding the files (``data.root``).
    pattern : str
        Path of one file relative to ``root`` with ``{subject}`` and ``{run}`` fields
        (``sub-{subject:02d}/sub-{subject:02d}_run-{run}.xdf``); the suffix picks the reader
        (``.xdf``/``.xdfz``: ``read_xdf``; ``.csv``: ``read_lsl_csv``).
    runs : sequence of int or str
        The run values, one file each and one unit of the ``session`` split.
    n_subjects, subject_ids
        Exactly one: subjects ``1..n_subjects`` or the listed ids.
    events : mapping, optional
        Run -> {marker: event name}; key ``"*"`` applies to every run; other markers keep
        their name.
    channel_types, channel_aliases, strip_channel_chars
        Passed to the reader (channel labels as the file has them).
    options : mapping, optional
        Other keyword arguments of the reader (``eeg_stream``, ``marker_column``, ``sfreq``,
        ``unit``, ``rate_tolerance``, ...).
    sessions : mapping, optional
        Session name -> its runs, as for ``RecordingFiles``: the files of one session form one
        split unit (``None``: one session per file).
    """

    def __init__(self, root: str | Path, pattern: str, runs: Sequence[int | str],
                 n_subjects: int | None = None, subject_ids: Sequence[int] | None = None,
                 events: Mapping[str, Mapping[str, str]] | None = None,
                 channel_types: Mapping[str, str] | None = None,
                 channel_aliases: Mapping[str, str] | None = None,
                 strip_channel_chars: str = "", options: Mapping | None = None,
                 sessions: Mapping[str, Sequence[int | str]] | None = None) -> None:
        super().__init__(root, pattern, runs, n_subjects, subject_ids, events, sessions)
        suffix = Path(pattern).suffix.lower()
        if suffix not in _READERS:
            raise ValueError(f"pattern {pattern!r}: suffix {suffix!r} is not one of "
                             f"{sorted(_READERS)}")
        self.reader = _READERS[suffix]
        self.options = {**dict(options or {}), "channel_types": dict(channel_types or {}),
                        "channel_aliases": dict(channel_aliases or {}),
                        "strip_channel_chars": strip_channel_chars}
        allowed = set(inspect.signature(self.reader).parameters) - {"path"}
        unknown = sorted(set(self.options) - allowed)
        if unknown:
            raise ValueError(f"option(s) {unknown} are not options of {self.reader.__name__} "
                             f"(it takes {sorted(allowed)})")

    def _read(self, subject: int, run: int | str) -> mne.io.BaseRaw:
        raw = self.reader(self.existing_path(subject, run), **self.options)
        self.rename_events(raw, run)
        return raw
