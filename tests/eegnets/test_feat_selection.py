"""mRMR, PSO (Obj3) and SWLDA on feature matrices with planted informative features."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from eegnets.features import SWLDA, MRMRSelector, PSOSelector, obj3_terms


def _planted(n=200, n_features=30, informative=(3, 11, 17, 25), shift=1.5, seed=0):
    rng = np.random.default_rng(seed)
    y = np.repeat([0, 1], n // 2)
    X = rng.standard_normal((n, n_features))
    X[:, list(informative)] += shift * y[:, None]
    return X, y


def test_mrmr_prefers_a_new_informative_feature_over_redundant_copies():
    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 150)
    strong = 2.0 * y + rng.standard_normal(300)
    weak = 1.2 * y + rng.standard_normal(300)
    copies = strong[:, None] + 0.05 * rng.standard_normal((300, 2))
    X = np.column_stack([strong, copies, rng.standard_normal((300, 5)), weak])
    sel = MRMRSelector(n_features=2).fit(X, y)
    assert sel.ranking_[0] in (0, 1, 2)
    assert sel.ranking_[1] == 8                 # the weak but new feature, not a copy
    # relevance alone would have taken two copies of the strong feature
    assert set(np.argsort(sel.relevance_)[-2:]) <= {0, 1, 2}
    assert sel.transform(X).shape == (300, 2)


def test_obj3_terms_match_the_pairwise_definition():
    rng = np.random.default_rng(1)
    X, y = rng.standard_normal((12, 3)), np.array([0] * 5 + [1] * 4 + [2] * 3)
    intra, inter = obj3_terms(X, y)
    d = np.abs(X[:, None, :] - X[None, :, :])             # (n, n, M), ordered pairs
    same = y[:, None] == y[None, :]
    np.testing.assert_allclose(intra, d[same].sum(axis=0))     # eq. 2.24 (k = l adds 0)
    np.testing.assert_allclose(inter, d[~same].sum(axis=0))    # eq. 2.25


def test_pso_finds_the_planted_subset():
    X, y = _planted()
    sel = PSOSelector(n_features=4, n_particles=20, n_iterations=60).fit(X, y)
    assert set(np.flatnonzero(sel.get_support())) == {3, 11, 17, 25}
    assert np.all(np.diff(sel.history_) <= 0)                  # best-so-far never worsens
    assert sel.transform(X).shape == (200, 4)


def test_pso_reaches_the_brute_force_optimum_of_obj3():
    X, y = _planted(n=80, n_features=9, informative=(2, 5), shift=0.8, seed=4)
    X[:, 7] *= 1e3                                       # units must not matter (z-scored)
    sel = PSOSelector(n_features=3, n_particles=15, n_iterations=40).fit(X, y)
    intra, inter = obj3_terms(X / X.std(axis=0), y)
    best = min(intra[list(s)].sum() / (1e-6 + inter[list(s)].sum())
               for s in combinations(range(9), 3))
    assert sel.objective_ == pytest.approx(best)


def test_pso_argument_errors():
    X, y = _planted(n=20, n_features=5, informative=(1,))
    with pytest.raises(ValueError, match=r"n_features must be an integer in 1..5"):
        PSOSelector(n_features=6).fit(X, y)
    with pytest.raises(ValueError, match="n_particles must be a positive integer"):
        PSOSelector(n_features=2, n_particles=0).fit(X, y)


def test_swlda_selects_the_informative_features_and_classifies():
    X, y = _planted(n=600, n_features=40, informative=(4, 9, 30), shift=1.0)
    clf = SWLDA().fit(X[::2], y[::2])                    # thesis [44]: 0.10 / 0.15
    assert {4, 9, 30} <= set(np.flatnonzero(clf.support_))
    assert clf.support_.sum() <= 6                       # few noise features enter
    # Bayes accuracy with three unit-shift features: Phi(sqrt(3) / 2) = 0.81
    assert clf.score(X[1::2], y[1::2]) > 0.74
    strict = SWLDA(p_enter=0.01, p_remove=0.05).fit(X[::2], y[::2])
    assert set(np.flatnonzero(strict.support_)) == {4, 9, 30}
    with pytest.raises(ValueError, match="Only binary classification is supported"):
        SWLDA().fit(X, np.arange(600) % 3)
    with pytest.raises(ValueError, match="need 0 < p_enter < p_remove <= 1"):
        SWLDA(p_enter=0.2, p_remove=0.1).fit(X, y)
