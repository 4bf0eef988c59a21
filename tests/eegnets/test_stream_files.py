"""LSL recordings: XDF files (written here by a minimal XDF 1.0 writer) and CSV exports in
the Muse layout, read back into ``Raw`` + annotations; every bad file is an error naming the
stream or column at fault."""

from __future__ import annotations

import struct
from pathlib import Path

import mne
import numpy as np
import pytest

from eegnets.epochs import load_subject_epochs
from eegnets.stream_files import StreamRecordings, read_lsl_csv, read_xdf, sample_clock
from eegnets.synthetic import SyntheticP300

T0 = 1000.0          # LSL clock of the first EEG sample (s)
SFREQ = 250.0
N = 1500             # 6 s


# --- a minimal XDF 1.0 writer: magic "XDF:", then chunks [varlen length][tag][content] ---

def _varlen(n: int) -> bytes:
    if n < 256:
        return b"\x01" + struct.pack("<B", n)
    if n < 2**32:
        return b"\x04" + struct.pack("<I", n)
    return b"\x08" + struct.pack("<Q", n)


def _chunk(tag: int, content: bytes, stream_id: int | None = None) -> bytes:
    body = struct.pack("<H", tag) + (b"" if stream_id is None else
                                     struct.pack("<I", stream_id)) + content
    return _varlen(len(body)) + body


def _header(sid: int, name: str, kind: str, srate: float, fmt: str,
            channels: list[tuple[str, str, str]] | int) -> bytes:
    if isinstance(channels, int):
        n, desc = channels, ""
    else:
        n = len(channels)
        desc = "<desc><channels>" + "".join(
            f"<channel><label>{lab}</label><unit>{unit}</unit><type>{typ}</type></channel>"
            for lab, unit, typ in channels) + "</channels></desc>"
    xml = (f"<?xml version='1.0'?><info><name>{name}</name><type>{kind}</type>"
           f"<channel_count>{n}</channel_count><nominal_srate>{srate}</nominal_srate>"
           f"<channel_format>{fmt}</channel_format><source_id>{name}-{sid}</source_id>"
           f"{desc}</info>")
    return _chunk(2, xml.encode(), sid)


def _samples(sid: int, stamps: np.ndarray, values: list) -> bytes:
    out = [_varlen(len(stamps))]
    for t, row in zip(stamps, values, strict=True):
        out.append(b"\x08" + struct.pack("<d", t))
        if isinstance(row[0], str):
            out.extend(_varlen(len(v.encode())) + v.encode() for v in row)
        else:
            out.append(np.asarray(row, dtype="<f4").tobytes())
    return _chunk(3, b"".join(out), sid)


def _footer(sid: int, stamps: np.ndarray) -> bytes:
    xml = (f"<?xml version='1.0'?><info><first_timestamp>{stamps[0]}</first_timestamp>"
           f"<last_timestamp>{stamps[-1]}</last_timestamp>"
           f"<sample_count>{len(stamps)}</sample_count></info>")
    return _chunk(6, xml.encode(), sid)


def write_xdf(path: Path, streams: list[dict]) -> Path:
    """Each stream: name, type, srate, fmt ("float32" or "string"), channels (list of
    (label, unit, type) or a count), stamps (n,), values (n, C) floats or lists of str."""
    parts = [b"XDF:", _chunk(1, b"<?xml version='1.0'?><info><version>1.0</version></info>")]
    for sid, s in enumerate(streams, start=1):
        parts.append(_header(sid, s["name"], s["type"], s["srate"], s["fmt"], s["channels"]))
    for sid, s in enumerate(streams, start=1):
        for i in range(0, len(s["stamps"]), 400):          # several Samples chunks
            parts.append(_samples(sid, s["stamps"][i:i + 400], list(s["values"][i:i + 400])))
    for sid, s in enumerate(streams, start=1):
        if len(s["stamps"]):
            parts.append(_footer(sid, s["stamps"]))
    path.write_bytes(b"".join(parts))
    return path


def _eeg_stream(name: str = "TestAmp", srate: float = SFREQ, unit: str = "microvolts",
                stamps: np.ndarray | None = None, values: np.ndarray | None = None) -> dict:
    rng = np.random.default_rng(0)
    if stamps is None:
        stamps = T0 + np.arange(N) / SFREQ + rng.uniform(-0.002, 0.002, N)  # LSL jitter
    if values is None:
        values = _signal_uv(len(stamps))
    return {"name": name, "type": "EEG", "srate": srate, "fmt": "float32",
            "channels": [("Fz", unit, "EEG"), ("Cz", unit, "EEG"), ("Pz", unit, "EEG"),
                         ("AUX1", "", "AUX")],
            "stamps": stamps, "values": values}


def _signal_uv(n: int) -> np.ndarray:
    t = np.arange(n) / SFREQ
    return np.stack([10 * np.sin(2 * np.pi * 3 * t), 5 * np.cos(2 * np.pi * 7 * t),
                     np.linspace(-20, 20, n), np.full(n, 42.0)], axis=1).astype(np.float32)


MARKERS = [("Target", T0 + 2.0), ("NonTarget", T0 + 3.5), ("Target", T0 + 4.004)]


def _marker_stream(markers=MARKERS, name: str = "Stim") -> dict:
    return {"name": name, "type": "Markers", "srate": 0, "fmt": "string", "channels": 1,
            "stamps": np.array([t for _, t in markers]), "values": [[m] for m, _ in markers]}


# --- XDF ---

def test_xdf_round_trip_values_rate_markers_and_montage(tmp_path):
    path = write_xdf(tmp_path / "rec.xdf", [_marker_stream(), _eeg_stream()])
    raw = read_xdf(path)
    assert raw.ch_names == ["Fz", "Cz", "Pz", "AUX1"]
    assert raw.info["sfreq"] == SFREQ and raw.n_times == N
    assert raw.get_channel_types() == ["eeg", "eeg", "eeg", "misc"]
    expected = _signal_uv(N).T
    np.testing.assert_allclose(raw.get_data(picks="eeg"), expected[:3] * 1e-6, rtol=1e-6)
    np.testing.assert_allclose(raw.get_data(picks="misc")[0], 42.0)     # misc: not scaled
    # markers at their time after the first EEG sample, on the sample grid (4 ms)
    assert list(raw.annotations.description) == ["Target", "NonTarget", "Target"]
    np.testing.assert_allclose(raw.annotations.onset, [2.0, 3.5, 4.004], atol=0.006)
    assert np.linalg.norm(raw.info["chs"][0]["loc"][:3]) > 0.05        # Fz has a position
    assert raw.filenames[0] == path


def test_xdf_units_are_converted_to_volts(tmp_path):
    raw = read_xdf(write_xdf(tmp_path / "mv.xdf", [_eeg_stream(unit="mV")]))
    assert raw.get_data(picks="Fz").max() == pytest.approx(10e-3, rel=1e-3)
    assert len(raw.annotations) == 0                                     # no marker stream
    with pytest.raises(ValueError, match=r"'TestAmp', channel 'Fz'.*furlongs"):
        read_xdf(write_xdf(tmp_path / "bad_unit.xdf", [_eeg_stream(unit="furlongs")]))
    # unit= overrides what the stream declares
    raw = read_xdf(tmp_path / "bad_unit.xdf", unit="V")
    assert raw.get_data(picks="Fz").max() == pytest.approx(10.0, rel=1e-3)
    # a header without desc/channels: labels and unit must be given
    bare = write_xdf(tmp_path / "bare.xdf", [{**_eeg_stream(), "channels": 4}])
    with pytest.raises(ValueError, match=r"'TestAmp': 4 channels but labels \[\].*channel_names"):
        read_xdf(bare)
    names = ["Fz", "Cz", "Pz", "Oz"]
    with pytest.raises(ValueError, match=r"channel 'Fz': no unit given; pass unit=uV"):
        read_xdf(bare, channel_names=names)
    raw = read_xdf(bare, channel_names=names, unit="uV")
    assert raw.get_channel_types() == ["eeg"] * 4
    np.testing.assert_allclose(raw.get_data(picks="Oz")[0], 42e-6, rtol=1e-6)


def test_xdf_stream_choice_errors_name_the_streams(tmp_path):
    two = write_xdf(tmp_path / "two.xdf", [_eeg_stream("AmpA"), _eeg_stream("AmpB")])
    with pytest.raises(ValueError, match=r"2 streams of type 'EEG'.*'AmpA'.*'AmpB'.*eeg_stream"):
        read_xdf(two)
    assert read_xdf(two, eeg_stream="AmpB").n_times == N
    with pytest.raises(ValueError, match=r"no stream named 'AmpC'.*'AmpA'"):
        read_xdf(two, eeg_stream="AmpC")
    only_markers = write_xdf(tmp_path / "markers.xdf", [_marker_stream()])
    with pytest.raises(ValueError, match=r"no stream of type 'EEG'.*'Stim' \(type 'Markers'"):
        read_xdf(only_markers)
    two_markers = write_xdf(tmp_path / "m2.xdf", [_eeg_stream(), _marker_stream(name="M1"),
                                                  _marker_stream(name="M2")])
    with pytest.raises(ValueError, match=r"2 streams of type 'Markers'.*marker_stream=NAME"):
        read_xdf(two_markers)
    assert len(read_xdf(two_markers, marker_stream="M2").annotations) == 3


def test_xdf_rate_and_missing_samples_are_checked(tmp_path):
    # header says 256 Hz, the timestamps say 250 Hz
    with pytest.raises(ValueError, match=r"stream 'TestAmp'.*250\.0\d* Hz.*nominal rate is 256"):
        read_xdf(write_xdf(tmp_path / "rate.xdf", [_eeg_stream(srate=256.0)]))
    # 0.4 s of samples lost in the middle: later timestamps jump
    stamps = T0 + np.arange(N) / SFREQ
    keep = np.r_[0:700, 800:N]
    gap = _eeg_stream(stamps=stamps[keep], values=_signal_uv(N)[keep])
    with pytest.raises(ValueError, match=r"stream 'TestAmp'.*not a regular clock.*after "
                                         r"sample 699"):
        read_xdf(write_xdf(tmp_path / "gap.xdf", [gap]))
    # markers outside the EEG recording are an error unless dropped on request
    late = write_xdf(tmp_path / "late.xdf", [_eeg_stream(),
                                             _marker_stream([*MARKERS, ("Target", T0 + 60)])])
    with pytest.raises(ValueError, match=r"marker stream 'Stim'.*1 marker\(s\) outside"):
        read_xdf(late)
    assert len(read_xdf(late, drop_outside_markers=True).annotations) == 3


def test_sample_clock_fits_rate_and_tolerates_bounded_jitter():
    rng = np.random.default_rng(1)
    t = 5.0 + np.arange(20000) / 255.9 + rng.uniform(-0.01, 0.01, 20000)
    t0, rate = sample_clock(t, 256.0, "x")          # 0.04 % off nominal: within 1 %
    assert rate == pytest.approx(255.9, rel=1e-5) and t0 == pytest.approx(5.0, abs=1e-3)
    with pytest.raises(ValueError, match="x: .*rate_tolerance"):
        sample_clock(t, 256.0, "x", rate_tolerance=1e-4)


# --- CSV (Muse / muselsl layout) ---

MUSE = ["TP9", "AF7", "AF8", "TP10", "Right AUX"]


def _write_csv(path: Path, n: int = 1024, sfreq: float = 256.0,
               markers: dict[int, str] | None = None, edit=None) -> Path:
    t = 1.7e9 + np.arange(n) / sfreq                # Unix-clock timestamps
    lines = ["timestamps," + ",".join(MUSE) + ",Marker0"]
    markers = {256: "Target", 512: "NonTarget"} if markers is None else markers
    for i in range(n):
        vals = [f"{(c + 1) * 10 * np.sin(i / 20):.4f}" for c in range(len(MUSE))]
        lines.append(f"{t[i]:.6f}," + ",".join(vals) + f",{markers.get(i, '')}")
    if edit:
        edit(lines)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_csv_round_trip_values_rate_and_markers(tmp_path):
    raw = read_lsl_csv(_write_csv(tmp_path / "muse.csv"), sfreq=256.0,
                       channel_types={"Right AUX": "misc"})
    assert raw.ch_names == MUSE and raw.info["sfreq"] == 256.0 and raw.n_times == 1024
    assert raw.get_channel_types() == ["eeg"] * 4 + ["misc"]
    i = np.arange(1024)
    np.testing.assert_allclose(raw.get_data(picks="AF7")[0], 20 * np.sin(i / 20) * 1e-6,
                               atol=1e-10)
    np.testing.assert_allclose(raw.get_data(picks="Right AUX")[0], 50 * np.sin(i / 20),
                               atol=1e-4)
    assert list(raw.annotations.description) == ["Target", "NonTarget"]   # empty: no event
    np.testing.assert_allclose(raw.annotations.onset, [1.0, 2.0], atol=1e-6)
    # without a nominal rate the timestamps give it
    assert read_lsl_csv(tmp_path / "muse.csv").info["sfreq"] == pytest.approx(256.0, rel=1e-6)


def test_csv_errors_name_the_file_column_and_line(tmp_path):
    path = _write_csv(tmp_path / "muse.csv")
    with pytest.raises(ValueError, match=r"muse.csv: no column 'Marker' \(marker_column\)"):
        read_lsl_csv(path, marker_column="Marker")
    with pytest.raises(ValueError, match=r"no column 'Fz' \(channels\)"):
        read_lsl_csv(path, channels=["TP9", "Fz"])
    with pytest.raises(ValueError, match=r"nominal rate is 250"):
        read_lsl_csv(path, sfreq=250.0)

    def bad_value(lines):
        lines[4] = lines[4].replace(lines[4].split(",")[2], "abc", 1)    # AF7 of line 5
    with pytest.raises(ValueError, match=r"bad.csv, line 5, column 'AF7': 'abc'"):
        read_lsl_csv(_write_csv(tmp_path / "bad.csv", edit=bad_value))

    def swap(lines):
        lines[10], lines[11] = lines[11], lines[10]
    with pytest.raises(ValueError, match=r"column 'timestamps': timestamps must increase, but "
                                         r"line 12 .* not after line 11"):
        read_lsl_csv(_write_csv(tmp_path / "swap.csv", edit=swap))

    def drop(lines):
        del lines[300:400]                                               # 100 samples lost
    with pytest.raises(ValueError, match=r"drop.csv, column 'timestamps'.*not a regular clock"):
        read_lsl_csv(_write_csv(tmp_path / "drop.csv", edit=drop))
    # with marker_column=None every other column is a channel: the marker cells are no number
    with pytest.raises(ValueError, match=r"line 2, column 'Marker0': '' is not a number"):
        read_lsl_csv(path, marker_column=None)


# --- a folder of recordings as a RecordingSource ---

def _p300_raws() -> list[mne.io.BaseRaw]:
    return SyntheticP300(n_subjects=1, n_sessions=2, trials_per_session=6, seed=3).load(1)


def _raw_to_xdf(raw: mne.io.BaseRaw, path: Path) -> None:
    """An LSL-style recording of a synthetic P300 session: EEG in µV, markers Target /
    NonTarget at the flashes (fixation and cue markers kept as they are)."""
    sf = raw.info["sfreq"]
    stamps = 500.0 + np.arange(raw.n_times) / sf
    codes = {"target": "Target", "nontarget": "NonTarget"}
    ann = raw.annotations
    markers = [(codes.get(d, d), 500.0 + o) for d, o in zip(ann.description, ann.onset,
                                                            strict=True)]
    eeg = {"name": "Amp", "type": "EEG", "srate": sf, "fmt": "float32",
           "channels": [(c, "uV", "EEG") for c in raw.ch_names], "stamps": stamps,
           "values": (raw.get_data() * 1e6).T}
    path.parent.mkdir(parents=True, exist_ok=True)
    write_xdf(path, [eeg, _marker_stream(markers)])


def test_stream_recordings_feed_the_p300_paradigm(tmp_path, p300_paradigm):
    raws = _p300_raws()
    for run, raw in enumerate(raws, start=1):
        _raw_to_xdf(raw, tmp_path / "sub-01" / f"sub-01_run-{run}.xdf")
    source = StreamRecordings(tmp_path, "sub-{subject:02d}/sub-{subject:02d}_run-{run}.xdf",
                              runs=[1, 2], n_subjects=1,
                              events={"*": {"Target": "target", "NonTarget": "nontarget"}})
    assert source.subjects == [1]
    epochs = load_subject_epochs(source, 1, p300_paradigm)
    n_target = sum(int((r.annotations.description == "target").sum()) for r in raws)
    assert epochs.X.shape[1:] == (3, p300_paradigm.n_times)
    assert int(epochs.y.sum()) == n_target and len(epochs) == 5 * n_target
    assert sorted(set(epochs.session)) == [1, 2]
    # both files grouped into one session: one split unit
    grouped = StreamRecordings(tmp_path, source.pattern, runs=[1, 2], n_subjects=1,
                               events=source.events, sessions={"a": [1, 2]})
    assert grouped.session_names(1) == ["a", "a"]
    assert set(load_subject_epochs(grouped, 1, p300_paradigm).session) == {1}


def test_stream_recordings_check_their_description(tmp_path):
    with pytest.raises(ValueError, match=r"suffix '.edf'"):
        StreamRecordings(tmp_path, "s{subject}_{run}.edf", runs=[1], n_subjects=1)
    with pytest.raises(ValueError, match=r"\['marker_colum'\] are not options of read_lsl_csv"):
        StreamRecordings(tmp_path, "s{subject}_{run}.csv", runs=[1], n_subjects=1,
                         options={"marker_colum": "M"})
    source = StreamRecordings(tmp_path, "s{subject}_{run}.csv", runs=[1], n_subjects=1,
                              options={"sfreq": 256.0})
    with pytest.raises(FileNotFoundError, match=r"s1_1.csv: no such file \(subject 1, run 1"):
        source.load(1)
    _write_csv(tmp_path / "s1_1.csv")
    (raw,) = source.load(1)
    assert raw.info["sfreq"] == 256.0 and len(raw.annotations) == 2
