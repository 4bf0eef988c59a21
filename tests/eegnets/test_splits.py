"""Evaluation protocols: session hold-out (4:1), stratified k-fold and leave one subject
out."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.epochs import SubjectEpochs, evaluation_units
from eegnets.splits import split_validation, train_test_indices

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
        train_test_indices(Y, SESSION, "xval", 0)
    with pytest.raises(ValueError, match="at least 2 sessions.*kfold"):
        train_test_indices(Y, np.ones_like(Y), "session", 0)
    with pytest.raises(ValueError, match="too few for a stratified validation"):
        split_validation(np.arange(4), np.array([0, 1, 2, 2]), 0.2, seed=0)
    with pytest.raises(ValueError, match="'loso' needs the pooled trials"):
        train_test_indices(Y, SESSION, "loso", 0)
    with pytest.raises(ValueError, match="holds out subject 9"):
        train_test_indices(Y, SESSION, "loso", 0, trial_subject=SESSION, held_out=9)


def _subject(subject: int, n: int, n_chans: int = 2) -> SubjectEpochs:
    return SubjectEpochs(X=np.full((n, n_chans, 5), subject, np.float32), y=np.arange(n) % 3,
                         session=np.repeat([1, 2], n // 2), ch_names=["C3", "C4"][:n_chans],
                         class_names=["left", "right", "feet"], sfreq=200.0, subject=subject)


def test_loso_never_mixes_subjects_and_tests_each_subject_once():
    units = evaluation_units([_subject(s, n) for s, n in ((1, 30), (2, 36), (3, 42))], "loso")
    assert [u.subject for u in units] == [1, 2, 3]
    tested = []
    for run, unit in enumerate(units):
        train, test = train_test_indices(unit.y, unit.session, "loso", run,
                                         trial_subject=unit.trial_subject,
                                         held_out=unit.subject)
        assert set(unit.trial_subject[test]) == {unit.subject}
        assert unit.subject not in set(unit.trial_subject[train])
        assert (unit.X[test] == unit.subject).all()           # the trials are that subject's
        fit, val = split_validation(train, unit.y, 0.2, seed=run)
        assert unit.subject not in set(unit.trial_subject[np.concatenate([fit, val])])
        tested.append(test)
    assert sorted(np.concatenate(tested).tolist()) == list(range(30 + 36 + 42))


def test_evaluation_units_within_subject_and_errors():
    subjects = [_subject(1, 30), _subject(2, 30)]
    assert all(u is e for u, e in zip(evaluation_units(subjects, "kfold"), subjects,
                                      strict=True))
    with pytest.raises(ValueError, match="at least 2 distinct subjects"):
        evaluation_units([subjects[0], subjects[0]], "loso")
    with pytest.raises(ValueError, match="cannot be pooled"):
        evaluation_units([subjects[0], _subject(2, 30, n_chans=1)], "loso")
