"""Epoching real-looking recordings, and clear errors on bad input."""

from __future__ import annotations

import dataclasses

import mne
import numpy as np
import pytest

from eegnets.epochs import epochs_from_raw, load_subject_epochs
from eegnets.synthetic import SyntheticMotorImagery


@pytest.fixture(scope="module")
def raw():
    return SyntheticMotorImagery(n_subjects=1, n_sessions=1, trials_per_session=6).load(1)[0]


def test_epochs_have_the_paradigm_shape(raw, mi_paradigm):
    X, y = epochs_from_raw(raw, mi_paradigm, "rec")
    assert X.shape == (6, 6, mi_paradigm.n_times) and X.dtype == np.float32
    assert sorted(np.bincount(y).tolist()) == [2, 2, 2]


def test_labels_follow_the_annotations(raw, mi_paradigm):
    _, y = epochs_from_raw(raw, mi_paradigm, "rec")
    cues = [a["description"] for a in raw.annotations if a["description"] != "fixation"]
    assert [mi_paradigm.classes[i] for i in y] == cues


def test_subject_epochs_keep_sessions(mi_paradigm):
    src = SyntheticMotorImagery(n_subjects=1, n_sessions=3, trials_per_session=3)
    e = load_subject_epochs(src, 1, mi_paradigm)
    assert len(e) == 9 and e.session.tolist() == [1] * 3 + [2] * 3 + [3] * 3
    assert e.ch_names == list(mi_paradigm.picks)


def test_missing_channel_is_named(raw, mi_paradigm):
    with pytest.raises(ValueError, match=r"rec: channel\(s\) \['C4'\]"):
        epochs_from_raw(raw.copy().drop_channels(["C4"]), mi_paradigm, "rec")


def test_wrong_sampling_rate_is_an_error_unless_resampling(raw, mi_paradigm):
    slow = raw.copy().resample(160.0, verbose="error")
    with pytest.raises(ValueError, match="160.0 Hz.*expects 200.0 Hz.*resample"):
        epochs_from_raw(slow, mi_paradigm, "rec")
    X, _ = epochs_from_raw(slow, dataclasses.replace(mi_paradigm, resample=True), "rec")
    assert X.shape[2] == mi_paradigm.n_times


def test_nan_is_located(raw, mi_paradigm):
    bad = raw.copy()
    bad._data[2, 400] = np.nan   # C4 at 2.0 s
    with pytest.raises(ValueError, match=r"'C4' at 2.000 s"):
        epochs_from_raw(bad, mi_paradigm, "rec")


def test_epoch_past_the_end_is_not_dropped_silently(raw, mi_paradigm):
    long = dataclasses.replace(mi_paradigm, tmax_s=30.0)
    with pytest.raises(ValueError, match="do not fit in the recording"):
        epochs_from_raw(raw, long, "rec")


def test_unknown_annotations_are_reported(raw, mi_paradigm):
    other = raw.copy().set_annotations(mne.Annotations([1.0, 5.0], [1.0, 1.0], ["T1", "left"]))
    with pytest.raises(ValueError, match=r"\['T1'\] have no class.*data.paradigm.ignore"):
        epochs_from_raw(other, mi_paradigm, "rec")
    only_ignored = raw.copy().set_annotations(mne.Annotations([1.0], [1.0], ["fixation"]))
    with pytest.raises(ValueError, match=r"none of the annotations \['fixation'\]"):
        epochs_from_raw(only_ignored, mi_paradigm, "rec")


def test_bad_segments_and_ignored_events_do_not_count(raw, mi_paradigm):
    marked = raw.copy()
    marked.annotations.append(0.1, 0.2, "BAD_blink")
    X, _ = epochs_from_raw(marked, mi_paradigm, "rec")
    assert len(X) == 6


def test_paradigm_validation(mi_paradigm):
    with pytest.raises(ValueError, match="tmax_s"):
        dataclasses.replace(mi_paradigm, tmin_s=2.0, tmax_s=1.0)
    with pytest.raises(ValueError, match="tongue"):
        dataclasses.replace(mi_paradigm, event_map={"t": "tongue"})
