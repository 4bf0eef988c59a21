"""Evaluation protocols: within subject (thesis 4.5.2, 4.7.1) and across subjects.

``session``: the thesis records five sessions per subject; run ``r`` tests on session
``r mod n_sessions`` and trains on the others (4:1 with five sessions).
``kfold``: stratified k-fold over trials (seeded); run ``r`` tests on fold ``r mod k``.
``loso``: leave one subject out, on the trials of several subjects pooled
(``epochs.evaluation_units``): the held-out subject is tested, every other subject trains;
the fold is fixed by the held-out subject, so run ``r`` only changes the seed.
The validation set (for the best checkpoint) is a stratified share of the training part, so
under ``loso`` it comes from the training subjects only.

Every scored class must be in every held-out unit and in its training part, or CA and kappa
of that unit measure a different task (a unit holding only ``feet`` trials scores 100 % for a
decoder that always says ``feet``). ``check_units`` checks this before any training;
``resolve_protocol`` turns a failure into an error, or on request into stratified folds.
``runs: null`` (``resolve_runs``) gives one run per held-out unit.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
from sklearn.model_selection import StratifiedKFold, train_test_split

from eegnets.epochs import SubjectEpochs

PROTOCOLS = ("session", "kfold", "loso")
ON_MISSING_CLASS = ("error", "stratified")


class MissingClassError(ValueError):
    """A held-out unit (or the training part beside it) has no trials of a scored class.

    Parameters
    ----------
    message : str
        The whole message: subject, protocol, every failing unit and the fixes.
    problems : list of str
        One line per failing unit and part ("S001R06.edf: the test part has no ...").
    """

    def __init__(self, message: str, problems: Sequence[str]) -> None:
        super().__init__(message)
        self.problems = list(problems)


def train_test_indices(y: np.ndarray, session: np.ndarray, protocol: str, run: int,
                       n_folds: int = 5, seed: int = 0, trial_subject: np.ndarray | None = None,
                       held_out: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the training and test trials of run ``run``. ``loso`` needs
    ``trial_subject`` (the subject of each trial) and the ``held_out`` subject."""
    if protocol == "session":
        sessions = np.unique(session)
        if len(sessions) < 2:
            raise ValueError("protocol 'session' needs at least 2 sessions, the recording has "
                             f"{len(sessions)}; use data.split.protocol=kfold")
        held = sessions[run % len(sessions)]
        return np.flatnonzero(session != held), np.flatnonzero(session == held)
    if protocol == "kfold":
        folds = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
        train, test = list(folds.split(np.zeros(len(y)), y))[run % n_folds]
        return train, test
    if protocol == "loso":
        if trial_subject is None or held_out is None:
            raise ValueError("protocol 'loso' needs the pooled trials of several subjects "
                             "(trial_subject) and the held_out subject")
        subjects = np.unique(trial_subject)
        if held_out not in subjects or len(subjects) < 2:
            raise ValueError(f"protocol 'loso' holds out subject {held_out} of subjects "
                             f"{subjects.tolist()}: it needs it and at least one other")
        return np.flatnonzero(trial_subject != held_out), np.flatnonzero(
            trial_subject == held_out)
    raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")


def run_seed(base_seed: int, subject: int, run: int) -> int:
    """Seed of one (subject, run) fit, recorded in ``metrics.csv``."""
    return int(base_seed) + 1000 * int(subject) + int(run)


def split_validation(train: np.ndarray, y: np.ndarray, fraction: float, seed: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Stratified (fit, validation) split of the training indices ``train``."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"val_fraction must be in (0, 1), got {fraction}")
    counts = np.bincount(y[train])
    n_val = int(np.ceil(fraction * len(train)))
    n_classes = int(np.count_nonzero(counts))
    if counts[counts > 0].min() < 2 or n_val < n_classes or len(train) - n_val < n_classes:
        raise ValueError(f"{len(train)} training trials (per class {counts.tolist()}) are too "
                         f"few for a stratified validation share of {fraction}: every class "
                         "needs trials on both sides; record more trials or change "
                         "data.split.val_fraction")
    fit, val = train_test_split(train, test_size=fraction, stratify=y[train], random_state=seed)
    return np.sort(fit), np.sort(val)


def held_out_units(epochs: SubjectEpochs, protocol: str, n_folds: int = 5) -> list[str]:
    """Labels of the units that the runs of ``protocol`` hold out in turn.

    Parameters
    ----------
    epochs : SubjectEpochs
        One subject's epochs (or, for ``loso``, the pooled epochs with ``subject`` held out).
    protocol : {"session", "kfold", "loso"}
        The evaluation protocol.
    n_folds : int
        Folds of ``kfold``.

    Returns
    -------
    list of str
        Run ``r`` tests unit ``r mod len``: the sessions (``SubjectEpochs.session_label``),
        ``"fold k of n"``, or under ``loso`` the one held-out subject.
    """
    if protocol == "session":
        return [epochs.session_label(int(s)) for s in np.unique(epochs.session)]
    if protocol == "kfold":
        return [f"fold {k + 1} of {n_folds}" for k in range(n_folds)]
    if protocol == "loso":
        return [f"subject {epochs.subject}"]
    raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")


def check_units(epochs: SubjectEpochs, protocol: str, n_folds: int = 5, seed: int = 0) -> None:
    """Check that every held-out unit of ``protocol`` and its training part hold trials of
    every class of ``epochs.class_names``.

    Stratified folds hold every class whatever their ``seed`` once each class has at least
    ``n_folds`` trials, so one seed checks the folds of every run.

    Parameters
    ----------
    epochs : SubjectEpochs
        One subject's epochs (pooled for ``loso``).
    protocol : {"session", "kfold", "loso"}
        The evaluation protocol.
    n_folds : int
        Folds of ``kfold``.
    seed : int
        Shuffling seed of the folds.

    Raises
    ------
    MissingClassError
        Naming the subject, each failing unit (its file, or session and files, or fold), the
        part (test or training), the missing classes and the classes it has.
    """
    problems = []
    for run, label in enumerate(held_out_units(epochs, protocol, n_folds)):
        with warnings.catch_warnings():  # too few trials for n_folds: reported below instead
            warnings.filterwarnings("ignore", ".*least populated class.*")
            train, test = train_test_indices(
                epochs.y, epochs.session, protocol, run, n_folds=n_folds, seed=seed,
                trial_subject=epochs.trial_subject, held_out=epochs.subject)
        for part, idx in (("test", test), ("training", train)):
            present = np.bincount(epochs.y[idx], minlength=len(epochs.class_names))
            missing = [c for c, n in zip(epochs.class_names, present, strict=True) if n == 0]
            if missing:
                held = {c: int(n) for c, n in zip(epochs.class_names, present, strict=True) if n}
                problems.append(f"{label}: the {part} part has no {missing} trials "
                                f"(it has {held})")
    if problems:
        raise MissingClassError(
            f"subject {epochs.subject}, protocol {protocol!r}: every scored class must be in "
            "every held-out unit and in its training part; " + "; ".join(problems) + ". Group "
            "the files into sessions that hold every class (data.source.sessions), use "
            "data.split.protocol=kfold, or set data.split.on_missing_class=stratified",
            problems)


def resolve_protocol(epochs: SubjectEpochs, protocol: str, n_folds: int = 5,
                     on_missing_class: str = "error", seed: int = 0) -> str:
    """The protocol ``epochs`` are evaluated with, checked by ``check_units``.

    Parameters
    ----------
    epochs : SubjectEpochs
        One subject's epochs (pooled for ``loso``).
    protocol : {"session", "kfold", "loso"}
        The configured protocol (``data.split.protocol``).
    n_folds : int
        Folds of ``kfold`` and of the fall-back.
    on_missing_class : {"error", "stratified"}
        What a ``session`` unit without a class does: raise, or warn (naming the units) and
        fall back to stratified ``n_folds``-fold, which must pass the check in turn.
    seed : int
        Shuffling seed of the folds.

    Returns
    -------
    str
        ``protocol``, or ``"kfold"`` after a fall-back.

    Raises
    ------
    MissingClassError
        Under ``"error"``, for ``kfold`` and ``loso``, or when the fall-back fails too.
    """
    if on_missing_class not in ON_MISSING_CLASS:
        raise ValueError(f"data.split.on_missing_class must be one of {ON_MISSING_CLASS}, got "
                         f"{on_missing_class!r}")
    try:
        check_units(epochs, protocol, n_folds, seed)
    except MissingClassError as err:
        if on_missing_class == "error" or protocol != "session":
            raise
        warnings.warn(f"subject {epochs.subject}: held-out units without every class: "
                      f"{'; '.join(err.problems)}; falling back to stratified {n_folds}-fold "
                      "(data.split.on_missing_class=stratified)", UserWarning, stacklevel=2)
        check_units(epochs, "kfold", n_folds, seed)
        return "kfold"
    return protocol


def resolve_runs(runs: int | None, units: Sequence[str], subject: int) -> int:
    """Runs for one subject.

    Parameters
    ----------
    runs : int or None
        The configured ``runs``; ``None``: one run per held-out unit.
    units : sequence of str
        The held-out units (``held_out_units``).
    subject : int
        Named in the warning.

    Returns
    -------
    int
        ``runs``, or ``len(units)``. Fewer runs than units leave units untested, which is
        warned about, naming them; more repeat units with new seeds.
    """
    if runs is None:
        return len(units)
    if int(runs) != runs or runs < 1:
        raise ValueError(f"runs must be a positive integer or null (one run per held-out "
                         f"unit), got {runs!r}")
    if runs < len(units):
        warnings.warn(f"subject {subject}: runs={runs} tests {runs} of its {len(units)} held-out "
                      f"units; {list(units[runs:])} are never tested (runs=null tests each "
                      "once)", UserWarning, stacklevel=2)
    return int(runs)
