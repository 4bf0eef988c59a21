"""Staged (hierarchical) binary classifiers: the 2-stage RBF-SVM for MI (2.4.3.3: MI present
or absent, then left or right) and the 3-stage hierarchical linear SVM for SSVEP (2.4.2.4:
SSVEP present or absent, then f1 or not, then f2 or f3).

Both are one :class:`CascadeClassifier`: stage i separates class ``order[i]`` from all the
classes after it; a trial goes down the cascade until a stage claims it, and the last stage
separates the final two classes. Each stage is trained only on the trials that reach it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data


class CascadeClassifier(ClassifierMixin, BaseEstimator):
    """Cascade of ``len(order) - 1`` binary copies of ``estimator`` (cloned per stage).

    Parameters
    ----------
    order : sequence
        The class labels in the order the stages peel them off; it must list every
        training class exactly once.
    estimator : BaseEstimator, optional
        The binary classifier of each stage; default ``StandardScaler`` + RBF ``SVC``.

    Attributes
    ----------
    classes_ : ndarray
        The training classes.
    stages_ : list of BaseEstimator
        One fitted estimator per stage, predicting 1 for "this stage's class".
    """

    def __init__(self, order: Sequence, estimator: BaseEstimator | None = None) -> None:
        self.order = order
        self.estimator = estimator

    def fit(self, X: np.ndarray, y: np.ndarray) -> CascadeClassifier:
        X, y = validate_data(self, X, y)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        order = list(self.order)
        if len(order) < 2 or sorted(order) != sorted(self.classes_.tolist()):
            raise ValueError(f"order must list each training class once, got order={order} "
                             f"for classes {self.classes_.tolist()}")
        base = self.estimator if self.estimator is not None else make_pipeline(
            StandardScaler(), SVC(kernel="rbf"))
        self.stages_ = []
        for i, label in enumerate(order[:-1]):
            reach = np.isin(y, order[i:])
            self.stages_.append(clone(base).fit(X[reach], (y[reach] == label).astype(int)))
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "stages_")
        X = validate_data(self, X, reset=False)
        order = list(self.order)
        out = np.full(len(X), order[-1], dtype=self.classes_.dtype)
        pending = np.ones(len(X), dtype=bool)
        for label, stage in zip(order[:-1], self.stages_, strict=True):
            if not pending.any():
                break
            idx = np.flatnonzero(pending)
            claimed = idx[stage.predict(X[idx]) == 1]
            out[claimed] = label
            pending[claimed] = False
        return out


def two_stage_mi_svm(rest_label, left_label, right_label, C: float = 1.0,
                     gamma: float | str = "scale") -> CascadeClassifier:
    """2-stage RBF-SVM of 2.4.3.3: rest vs MI, then left vs right (scaled features).

    Parameters
    ----------
    rest_label, left_label, right_label
        The class labels of rest, left-hand and right-hand imagery.
    C : float
        SVM regularisation of both stages.
    gamma : float or str
        RBF kernel width of both stages (scikit-learn's ``SVC(gamma=...)``).

    Returns
    -------
    CascadeClassifier
        Unfitted.
    """
    return CascadeClassifier(order=(rest_label, left_label, right_label),
                             estimator=make_pipeline(StandardScaler(),
                                                     SVC(kernel="rbf", C=C, gamma=gamma)))


def hierarchical_ssvep_svm(no_ssvep_label, f1_label, f2_label, f3_label,
                           C: float = 1.0) -> CascadeClassifier:
    """3-stage hierarchical linear SVM of 2.4.2.4: no SSVEP vs SSVEP, f1 vs not, f2 vs f3.

    Parameters
    ----------
    no_ssvep_label, f1_label, f2_label, f3_label
        The class labels of "no SSVEP" and of the three stimulus frequencies.
    C : float
        SVM regularisation of every stage.

    Returns
    -------
    CascadeClassifier
        Unfitted.
    """
    return CascadeClassifier(order=(no_ssvep_label, f1_label, f2_label, f3_label),
                             estimator=make_pipeline(StandardScaler(),
                                                     SVC(kernel="linear", C=C)))
