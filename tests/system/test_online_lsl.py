"""LSL input and output of the online system (4.5.1): an EEG outlet and inlet on the local
machine hand every sample over once, in the requested channel order; a drop-out shows as a
stall and a gap; streams that differ from the one asked for are refused by name; marker
streams carry checked JSON messages; a recording replays with its values."""

from __future__ import annotations

import json
import threading
import time
import uuid

import numpy as np
import pytest

pytest.importorskip("mne_lsl")

import mne  # noqa: E402
from mne_lsl.lsl import StreamInfo, StreamOutlet  # noqa: E402

from system.online import messages  # noqa: E402
from system.online.lsl_io import (  # noqa: E402
    EEGInlet,
    EEGOutlet,
    MarkerInlet,
    MarkerOutlet,
    StreamLost,
    StreamMismatch,
    replay,
)
from system.online.messages import MalformedMessage, decode, encode  # noqa: E402

SFREQ = 200.0  # the thesis' amplifier (4.5.1)
PUBLISHED = ["Fz", "C3", "Cz", "C4", "Pz"]  # channel k carries (k + 1) * 1000 + sample index
WANTED = ["C4", "Fz", "Pz"]  # a subset, in another order
SCALE = 1e-6  # the ramp in microvolts, published in volts


def unique(prefix: str) -> str:
    return f"{prefix}-{uuid.uuid4().hex}"


class Ramp:
    """Source whose sample ``i`` of channel ``k`` is ``((k + 1) * 1000 + i) µV``."""

    def __init__(self, n_channels: int) -> None:
        self.offsets = (np.arange(n_channels) + 1.0)[:, None] * 1000
        self.n = 0

    def __call__(self, n: int) -> np.ndarray:
        index = np.arange(self.n, self.n + n, dtype=float)
        self.n += n
        return (self.offsets + index) * SCALE


def sample_index(data: np.ndarray, channels: list[str]) -> np.ndarray:
    """The ramp's sample index in each column, checked to agree across the channels."""
    offsets = np.array([(PUBLISHED.index(c) + 1) * 1000 for c in channels], dtype=float)
    index = data / SCALE - offsets[:, None]
    np.testing.assert_allclose(index, np.broadcast_to(index[0], index.shape), atol=0.05)
    return np.round(index[0]).astype(int)


def gather(inlet: EEGInlet, n_pulls: int) -> tuple[np.ndarray, np.ndarray]:
    """``n_pulls`` pulls 50 ms apart, concatenated."""
    parts = []
    for _ in range(n_pulls):
        time.sleep(0.05)
        parts.append(inlet.pull())
    return np.concatenate([p[0] for p in parts], axis=1), np.concatenate([p[1] for p in parts])


def test_loopback_hands_over_every_sample_once_in_the_requested_channel_order() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, SFREQ, Ramp(len(PUBLISHED))), \
            EEGInlet(name, WANTED, SFREQ) as inlet:
        data, stamps = gather(inlet, 20)
    assert data.shape[0] == len(WANTED)
    assert data.shape[1] == stamps.size > 100  # ~1 s at 200 Hz
    index = sample_index(data, WANTED)  # also checks the rows are C4, Fz, Pz
    np.testing.assert_array_equal(np.diff(index), 1)  # contiguous: no loss, no duplicate
    np.testing.assert_allclose(np.diff(stamps), 1 / SFREQ, atol=1e-4)


def test_a_drop_out_stalls_the_inlet_and_leaves_a_gap() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, SFREQ, Ramp(len(PUBLISHED))) as outlet, \
            EEGInlet(name, WANTED, SFREQ) as inlet:
        first, _ = inlet.wait_for(40, timeout_s=5.0)
        before = np.concatenate([first, inlet.pull()[0]], axis=1)  # all queued so far
        outlet.pause(2.0)
        longest = 0.0
        deadline = time.monotonic() + 6.0
        while longest <= 1.5 and time.monotonic() < deadline:
            longest = max(longest, inlet.stalled_s)
            time.sleep(0.02)
        assert longest > 1.5
        after, _ = inlet.wait_for(int(SFREQ / 2), timeout_s=5.0)  # across the pause
        assert inlet.stalled_s < 0.5
    index = sample_index(np.concatenate([before, after], axis=1), WANTED)
    steps = np.diff(index)
    gaps = steps[steps != 1]
    assert gaps.size == 1  # one drop-out, otherwise contiguous
    assert 0.8 * 2.0 * SFREQ < gaps[0] < 1.5 * 2.0 * SFREQ  # ~400 samples lost


def test_wait_for_gives_up_on_a_silent_stream_and_keeps_what_it_had() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, SFREQ, Ramp(len(PUBLISHED))) as outlet, \
            EEGInlet(name, WANTED, SFREQ) as inlet:
        inlet.wait_for(10, timeout_s=5.0)
        outlet.pause(60.0)
        _, before = inlet.pull()
        with pytest.raises(StreamLost, match=name):
            inlet.wait_for(int(SFREQ), timeout_s=0.5)
        data, stamps = inlet.pull()  # what arrived between the pull and the pause is kept
        assert data.shape == (len(WANTED), stamps.size)
        assert stamps.size < SFREQ
        if stamps.size:
            assert np.all(np.diff(np.concatenate([before, stamps])) > 0)  # after, not again


def test_a_stream_at_another_rate_is_refused_naming_it_and_the_rate() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, 250.0, Ramp(len(PUBLISHED))), \
            pytest.raises(StreamMismatch, match=rf"{name}.*250 Hz.*200 Hz"):
        EEGInlet(name, WANTED, SFREQ)


def test_a_stream_without_a_channel_is_refused_naming_the_channel() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, SFREQ, Ramp(len(PUBLISHED))), \
            pytest.raises(StreamMismatch, match=rf"{name}.*\['O1', 'O2'\]"):
        EEGInlet(name, ["Cz", "O1", "O2"], SFREQ)


def test_no_stream_is_a_lost_stream_naming_it() -> None:
    name = unique("absent")
    with pytest.raises(StreamLost, match=name):
        EEGInlet(name, WANTED, SFREQ, timeout_s=0.3)
    with pytest.raises(StreamLost, match=name):
        MarkerInlet(name, timeout_s=0.3)


def test_a_marker_inlet_refuses_an_eeg_stream() -> None:
    name = unique("eeg")
    with EEGOutlet(name, PUBLISHED, SFREQ, Ramp(len(PUBLISHED))), \
            pytest.raises(StreamMismatch, match=name):
        MarkerInlet(name)


def test_an_error_of_the_source_is_raised_by_close_and_the_thread_ends() -> None:
    def broken(n: int) -> np.ndarray:
        raise ZeroDivisionError("no EEG today")

    outlet = EEGOutlet(unique("eeg"), PUBLISHED, SFREQ, broken).start()
    with pytest.raises(ZeroDivisionError, match="no EEG today"):
        outlet.close()
    wrong_shape = EEGOutlet(unique("eeg"), PUBLISHED, SFREQ, lambda n: np.zeros((2, n))).start()
    with pytest.raises(ValueError, match=rf"{wrong_shape.name}.*\(2, "):
        wrong_shape.close()
    names = {t.name for t in threading.enumerate()}
    assert f"EEGOutlet {outlet.name}" not in names
    assert f"EEGOutlet {wrong_shape.name}" not in names


def receive_all(inlet: MarkerInlet, n: int) -> tuple[list[dict], list[MalformedMessage]]:
    """Messages and errors from ``inlet`` until ``n`` messages came (or 5 s passed)."""
    received, errors = [], []
    deadline = time.monotonic() + 5.0
    while len(received) < n and time.monotonic() < deadline:
        try:
            received += inlet.receive(timeout_s=0.1)
        except MalformedMessage as error:
            errors.append(error)
    return received, errors


def test_markers_arrive_in_order_and_decoded() -> None:
    name = unique("markers")
    sent = [
        ("cue", {"phase": "locating", "action": "start_mi", "t": 1.5}),
        ("flash", {"t": 2.0, "index": 3, "body": 7}),
        ("end", {"t": 3.25, "reason": "grasped"}),
    ]
    with MarkerOutlet(name) as outlet, MarkerInlet(name) as inlet:
        assert outlet.wait_for_consumers(5.0)
        for kind, fields in sent:
            outlet.send(kind, **fields)
        received, errors = receive_all(inlet, len(sent))
    assert errors == []
    assert received == [{"kind": kind, **fields} for kind, fields in sent]


def test_a_malformed_marker_names_the_stream_and_the_field() -> None:
    name = unique("markers")
    info = StreamInfo(name, "Markers", 1, 0.0, "string", name)
    raw_outlet = StreamOutlet(info)
    good = [encode("selected_joint", t=1.0, joint=1), encode("selected_joint", t=2.0, joint=5)]
    bad = json.dumps({"kind": "selected_joint", "t": 1.5, "joint": "fifth"})
    try:
        with MarkerInlet(name) as inlet:
            assert raw_outlet.wait_for_consumers(5.0)
            raw_outlet.push_chunk([[good[0]], [bad], [good[1]]])
            received, errors = receive_all(inlet, 2)
    finally:
        del raw_outlet
    assert [m["joint"] for m in received] == [1, 5]  # neither neighbour of the bad one lost
    assert len(errors) == 1
    assert errors[0].field == "joint"
    assert f"marker stream {name!r}" in str(errors[0]) and "'joint'" in str(errors[0])


EXAMPLES = {
    "cue": {"phase": "locating", "action": "stop_mi", "t": 0.5},
    "view": {"t": 1.0, "objects": [
        {"body": 4, "class": "mug", "u": 320.5, "v": 240.0, "fully_visible": True},
        {"body": 6, "class": "banana", "u": 10.0, "v": 470.25, "fully_visible": False}]},
    "flash": {"t": 1.25, "index": 0, "body": 4},
    "selected_joint": {"t": 2.0, "joint": 5},
    "decoded": {"t": 2.5, "stage": "mi", "label": "left_hand", "probability": 0.875},
    "robot": {"t": 3.0, "q": [0.0, 0.1, -0.2, 0.3, -0.4, 0.5]},
    "end": {"t": 4.0, "reason": "timeout"},
    "request": {"t": 4.5, "phase": "locating", "duration_s": 2.505,
                "context": {"visible": {"4": True}, "selected": 1}},
    "block": {"t": 5.0, "samples": 501, "intent": "left"},
}


def test_every_kind_has_an_example() -> None:
    assert set(EXAMPLES) == set(messages.MESSAGE_FIELDS)


@pytest.mark.parametrize("kind", sorted(EXAMPLES))
def test_encode_decode_round_trip(kind: str) -> None:
    text = encode(kind, **EXAMPLES[kind])
    assert json.loads(text)["kind"] == kind
    assert decode(text, source="test") == {"kind": kind, **EXAMPLES[kind]}


def test_an_integer_time_decodes_as_a_float() -> None:
    message = decode('{"kind": "end", "t": 4, "reason": "done"}', source="test")
    assert message["t"] == 4.0 and isinstance(message["t"], float)


@pytest.mark.parametrize(("text", "field", "problem"), [
    ("not json", None, "not JSON"),
    ('["end"]', None, "JSON object"),
    ('{"kind": "end", "t": NaN, "reason": "x"}', None, "NaN"),
    ('{"t": 1.0}', "kind", "missing"),
    ('{"kind": "teleport", "t": 1.0}', "kind", "unknown message kind 'teleport'"),
    ('{"kind": "end", "t": 1.0}', "reason", "missing"),
    ('{"kind": "end", "t": "soon", "reason": "x"}', "t", "must be float"),
    ('{"kind": "end", "t": 1.0, "reason": "x", "extra": 1}', "extra", "not a field"),
    ('{"kind": "flash", "t": 1.0, "index": true, "body": 2}', "index", "must be int"),
    ('{"kind": "flash", "t": 1.0, "index": 1.5, "body": 2}', "index", "must be int"),
    ('{"kind": "robot", "t": 1.0, "q": [0, 0, 0]}', "q", "6 joint angles"),
    ('{"kind": "robot", "t": 1.0, "q": [0, 0, 0, 0, 0, "x"]}', "q[5]", "must be float"),
    ('{"kind": "view", "t": 1.0, "objects": [3]}', "objects[0]", "must be a dict"),
    ('{"kind": "view", "t": 1.0, "objects": [{"body": 1, "class": "mug", "u": 1, "v": 2}]}',
     "objects[0].fully_visible", "missing"),
])
def test_decode_names_the_source_and_the_field_at_fault(text: str, field: str | None,
                                                        problem: str) -> None:
    with pytest.raises(MalformedMessage, match=problem) as caught:
        decode(text, source="socket 'vision'")
    assert caught.value.field == field
    assert str(caught.value).startswith("socket 'vision'")
    if field is not None:
        assert repr(field) in str(caught.value)


def test_encode_refuses_what_decode_would() -> None:
    with pytest.raises(MalformedMessage, match="unknown message kind"):
        encode("teleport", t=1.0)
    with pytest.raises(MalformedMessage, match="'probability'.*missing"):
        encode("decoded", t=1.0, stage="p300", label="target")
    with pytest.raises(MalformedMessage, match="'probability'.*finite"):
        encode("decoded", t=1.0, stage="p300", label="target", probability=float("nan"))
    with pytest.raises(MalformedMessage, match="'joint'.*int"):
        encode("selected_joint", t=1.0, joint="1")


def test_replay_streams_the_recording_s_values(tmp_path) -> None:
    n_times, ch_names = 300, ["C1", "C2", "C3"]  # 1.5 s at 200 Hz, looped by the player
    values = (np.arange(3)[:, None] * 1000 + np.arange(n_times)) * SCALE
    info = mne.create_info(ch_names, SFREQ, "eeg")
    path = tmp_path / "tiny_raw.fif"
    mne.io.RawArray(values, info, verbose="error").save(path, verbose="error")
    name = unique("replay")
    player = replay(path, name, chunk_size=10)
    try:
        with EEGInlet(name, ["C3", "C1"], SFREQ) as inlet:
            data, _ = inlet.wait_for(int(SFREQ), timeout_s=5.0)
    finally:
        player.stop()
    in_file = mne.io.read_raw_fif(path, verbose="error").get_data()  # float32 on disk
    start = int(round(data[1, 0] / SCALE))  # C1 holds the sample index
    expected = in_file[[2, 0]][:, (start + np.arange(data.shape[1])) % n_times]
    np.testing.assert_allclose(data, expected, rtol=0, atol=1e-12)


def test_replay_of_a_missing_file_names_it(tmp_path) -> None:
    missing = tmp_path / "absent_raw.fif"
    with pytest.raises(FileNotFoundError, match="absent_raw.fif"):
        replay(missing, unique("replay"))
