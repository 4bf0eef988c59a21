"""Decoder models loaded from a measured confusion matrix (``confusion_matrix.csv`` layout)."""

import numpy as np
import pytest

from system.control.decoders import DecoderModel, load_confusion, mi_default, p300_default
from system.control.simulation import MI_CLASSES, Decoders, TaskConfig, mi_release_decoder

# as ``python train.py`` writes it for MI: true class, predicted classes, rejected ("no MI")
MI_CSV = """true,left,right,feet,rejected
left,70,10,5,15
right,4,80,6,10
feet,3,3,90,4
"""


def test_sampled_classes_converge_to_the_matrix_rows(tmp_path):
    path = tmp_path / "confusion_matrix.csv"
    path.write_text(MI_CSV)
    d = load_confusion(path, mi_default(), classes=("right", "left"))
    # task order (right = clockwise, left = counter-clockwise); "feet" moves no link, so it
    # joins "rejected" as "no decision"
    expected = np.array([[80, 4, 16], [10, 70, 20]]) / 100
    np.testing.assert_allclose(d.class_probabilities(MI_CLASSES), expected)
    rng = np.random.default_rng(0)
    for attended, row in enumerate(expected):
        draws = [d.decide(rng, MI_CLASSES, attended) for _ in range(20_000)]
        decided = np.array([c for _, c in draws])
        windows = np.array([t for t, _ in draws]) / (d.window_s + d.compute_s)
        freq = np.bincount(decided, minlength=MI_CLASSES) / decided.size
        np.testing.assert_allclose(freq, row[:-1] / (1 - row[-1]), atol=0.01)
        # geometric number of windows: mean 1 / P(decision), i.e. the "no decision" column
        assert 1 - 1 / windows.mean() == pytest.approx(row[-1], abs=0.01)
    assert (d.tpr, d.fpr) == pytest.approx((0.75, 0.07))  # macro averages of the 2-class table


def test_all_three_classes_and_measured_matrix_survives_in_the_loop(tmp_path):
    path = tmp_path / "confusion_matrix.csv"
    path.write_text(MI_CSV)
    d = load_confusion(path, mi_default())
    assert d.class_probabilities(3)[2].tolist() == pytest.approx([0.03, 0.03, 0.90, 0.04])
    with pytest.raises(ValueError, match="3 classes, the task needs 2"):
        d.class_probabilities(2)
    # the release of MI is the negation of the MI decision: no matrix, rates swapped
    release = mi_release_decoder(d, TaskConfig())
    assert release.confusion is None
    assert (release.tpr, release.fpr) == pytest.approx((1 - d.fpr, 1 - d.tpr))
    assert Decoders(mi=d).mi.confusion is not None


def test_event_detector_rates_from_a_binary_matrix(tmp_path):
    path = tmp_path / "confusion_matrix.csv"
    path.write_text("true,nontarget,target,rejected\nnontarget,95,5,0\ntarget,12,88,0\n")
    d = load_confusion(path, p300_default(), positive="target")
    assert (d.tpr, d.fpr) == pytest.approx((0.88, 0.05))
    assert d.latency_mean_s == p300_default().latency_mean_s and d.confusion is None


def test_confusion_errors(tmp_path):
    path = tmp_path / "confusion_matrix.csv"
    path.write_text(MI_CSV)
    with pytest.raises(ValueError, match="tongue"):
        load_confusion(path, mi_default(), classes=("left", "tongue"))
    with pytest.raises(ValueError, match="positive class"):
        load_confusion(path, p300_default(), positive="target")
    with pytest.raises(FileNotFoundError):
        load_confusion(tmp_path / "missing.csv", mi_default())
    with pytest.raises(ValueError, match="rows must sum to 1"):
        DecoderModel("x", 0.9, 0.1, confusion=((0.5, 0.2, 0.2), (0.1, 0.8, 0.1)))
    with pytest.raises(ValueError, match="K x"):
        DecoderModel("x", 0.9, 0.1, confusion=((1.0, 0.0),))
