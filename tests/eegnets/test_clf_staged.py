"""Staged SVMs: the 2-stage MI RBF-SVM (2.4.3.3) and the 3-stage SSVEP LSVM (2.4.2.4)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.pipeline import make_pipeline
from test_feat_ssvep import ssvep_epochs

from eegnets.classifiers import CascadeClassifier, hierarchical_ssvep_svm, two_stage_mi_svm
from eegnets.features import PSOSelector, SpectralPowerFeatures


def test_two_stage_mi_svm_on_separable_classes():
    """rest inside a ring of MI trials (not linearly separable), left/right on either side."""
    rng = np.random.default_rng(0)
    n = 90
    angle = rng.uniform(0, 2 * np.pi, n)
    side = np.where(np.cos(angle) < 0, "left", "right")
    mi = np.column_stack([3 * np.cos(angle), 3 * np.sin(angle)])
    rest = rng.standard_normal((n, 2)) * 0.5
    X = np.vstack([mi, rest]) + 0.2 * rng.standard_normal((2 * n, 2))
    y = np.concatenate([side, np.full(n, "rest")])
    clf = two_stage_mi_svm("rest", "left", "right").fit(X[::2], y[::2])
    assert len(clf.stages_) == 2
    assert clf.score(X[1::2], y[1::2]) > 0.9
    # the first stage alone says rest / MI
    stage1 = clf.stages_[0].predict(X[1::2])
    assert np.mean(stage1 == (y[1::2] == "rest")) > 0.9


def test_cascade_trains_each_stage_on_the_classes_that_reach_it():
    rng = np.random.default_rng(1)
    X = rng.standard_normal((80, 3)) + np.repeat(np.eye(4, 3) * 4, 20, axis=0)
    y = np.repeat([0, 1, 2, 3], 20)
    clf = CascadeClassifier(order=(3, 0, 1, 2)).fit(X, y)
    assert [s.n_features_in_ for s in clf.stages_] == [3, 3, 3]
    assert clf.stages_[1][-1].support_vectors_.shape[0] <= 60       # 3 classes reach stage 2
    assert clf.score(X, y) > 0.95
    with pytest.raises(ValueError, match="order must list each training class once"):
        CascadeClassifier(order=(0, 1, 2)).fit(X, y)


def test_hierarchical_ssvep_svm_on_spectral_features():
    """No SSVEP / 7 / 10 / 12 Hz epochs at O1, O2 -> 198 Welch features -> PSO -> 3 stages."""
    freqs = [0.0, 7.0, 10.0, 12.0] * 30
    X = ssvep_epochs(freqs, snr=0.6, seed=5)
    y = np.array([{0.0: "none", 7.0: "f1", 10.0: "f2", 12.0: "f3"}[f] for f in freqs])
    pipe = make_pipeline(SpectralPowerFeatures(200.0, method="welch"),
                         PSOSelector(n_features=12, n_particles=20, n_iterations=40),
                         hierarchical_ssvep_svm("none", "f1", "f2", "f3"))
    pipe.fit(X[:80], y[:80])
    assert len(pipe[-1].stages_) == 3
    assert pipe.score(X[80:], y[80:]) > 0.85
