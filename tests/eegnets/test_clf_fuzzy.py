"""Type-2 fuzzy classifiers on toy 2-D problems."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.classifiers import GeneralType2FuzzyClassifier, IntervalType2FuzzyClassifier


def _blobs(n=200, seed=0):
    rng = np.random.default_rng(seed)
    y = np.repeat([0, 1, 2], n)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    return centres[y] + rng.standard_normal((3 * n, 2)), y


@pytest.mark.parametrize("cls", [IntervalType2FuzzyClassifier, GeneralType2FuzzyClassifier])
def test_fuzzy_classifiers_on_gaussian_blobs(cls):
    X, y = _blobs()
    clf = cls().fit(X[::2], y[::2])
    # Bayes accuracy of these blobs is about 0.92
    assert clf.score(X[1::2], y[1::2]) > 0.85
    assert clf.decision_function(X[:5]).shape == (5, 3)


def test_footprint_of_uncertainty_is_ordered_and_nonempty():
    X, y = _blobs(seed=1)
    clf = IntervalType2FuzzyClassifier(n_subsets=4).fit(X, y)
    lower, principal, upper = clf.log_memberships(X[:50])
    assert (lower <= principal + 1e-12).all() and (principal <= upper + 1e-12).all()
    assert (upper - lower).mean() > 0.01                       # subsets disagree
    assert clf.means_.shape == (3, 4, 2)


def test_general_type2_lies_between_type1_and_interval_type2():
    """One zSlice at z = 1 is the principal type-1 set; K slices mix towards IT2."""
    X, y = _blobs(seed=2)
    it2 = IntervalType2FuzzyClassifier().fit(X, y)
    t1 = GeneralType2FuzzyClassifier(n_planes=1).fit(X, y)
    gt2 = GeneralType2FuzzyClassifier(n_planes=4).fit(X, y)
    _, principal, _ = t1.log_memberships(X)
    np.testing.assert_allclose(t1.decision_function(X), principal.sum(axis=2))
    s_it2, s_t1, s_gt2 = (c.decision_function(X) for c in (it2, t1, gt2))
    lo, hi = np.minimum(s_it2, s_t1), np.maximum(s_it2, s_t1)
    assert ((s_gt2 >= lo - 1e-9) & (s_gt2 <= hi + 1e-9)).all()


def test_fuzzy_argument_errors():
    X, y = _blobs(n=6)
    with pytest.raises(ValueError, match="needs at least 20"):
        IntervalType2FuzzyClassifier(n_subsets=10).fit(X, y)
    with pytest.raises(ValueError, match="n_planes must be a positive integer"):
        GeneralType2FuzzyClassifier(n_planes=0).fit(X, y)
