"""Evaluation protocols: session hold-out (4:1) and stratified k-fold."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.splits import split_validation, train_test_indices

pytestmark = pytest.mark.unit

Y = np.tile([0, 1, 2], 50)
SESSION = np.repeat([1, 2, 3, 4, 5], 30)


@pytest.mark.parametrize("run", range(7))
def test_session_protocol_holds_out_one_session(run):
    train, test = train_test_indices(Y, SESSION, "session", run)
    assert set(SESSION[test]) == {run % 5 + 1}
    assert len(train) == 4 * len(test)                  # 4:1 (4.5.2)
    assert not set(train) & set(test)


def test_kfold_covers_every_trial_once():
    tests = [train_test_indices(Y, SESSION, "kfold", r, n_folds=5, seed=1)[1] for r in range(5)]
    assert sorted(np.concatenate(tests).tolist()) == list(range(len(Y)))
    for t in tests:
        assert np.bincount(Y[t]).tolist() == [10, 10, 10]   # stratified


def test_validation_is_stratified_and_disjoint():
    train, _ = train_test_indices(Y, SESSION, "session", 0)
    fit, val = split_validation(train, Y, 0.2, seed=0)
    assert len(val) == 24 and not set(fit) & set(val) and set(fit) | set(val) == set(train)
    assert np.bincount(Y[val]).tolist() == [8, 8, 8]


def test_protocol_errors():
    with pytest.raises(ValueError, match="protocol must be one of"):
        train_test_indices(Y, SESSION, "loso", 0)
    with pytest.raises(ValueError, match="at least 2 sessions.*kfold"):
        train_test_indices(Y, np.ones_like(Y), "session", 0)
    with pytest.raises(ValueError, match="too few for a stratified validation"):
        split_validation(np.arange(4), np.array([0, 1, 2, 2]), 0.2, seed=0)
