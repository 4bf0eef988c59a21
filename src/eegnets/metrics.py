"""Classifier metrics of thesis 4.7.1: CA (eq. 4.12), TPR (eq. 4.13), FPR (eq. 4.14) and
Cohen's kappa (eqs. 4.15-4.16), computed from a confusion matrix.

Multi-class convention: the confusion matrix ``cm[i, j]`` counts trials of true class ``i``
predicted as ``j``. A decoder may also *reject* a trial (the "no MI" output of 4.3.1.3); that
is an extra last column, a prediction that is wrong for every true class. With two classes
(P300: non-target, target) TPR and FPR are those of the positive class, the last one, as in
eqs. 4.13-4.14. With more classes (MI) they are one-vs-rest per class, macro-averaged over
the true classes; a rejected trial is a false negative of its class and a true negative of
every other class. Kappa uses the
multi-class chance agreement ``p_e = sum_k (row_k / N) (col_k / N)``, which for two classes
is eq. 4.16 exactly; rejections count as a category of their own, as in scikit-learn.

Beside these (ours, not the thesis'): balanced accuracy, the mean recall over the true
classes, and for two-class decoders the ROC AUC of the target probability. With one target
in five flashes (P300) a decoder that always answers "non-target" has CA 80 % but balanced
accuracy 0.5 and AUC 0.5, so these say what CA alone cannot.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.stats import rankdata

from bcirun.timing import time_calls

REJECTED = -1  # label of a rejected trial ("no MI", 4.3.1.3)


@dataclass(frozen=True)
class ClassifierScores:
    """CA in percent, TPR and FPR in [0, 1], kappa in [-1, 1]."""

    ca: float
    tpr: float
    fpr: float
    kappa: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int) -> np.ndarray:
    """(K, K + 1) counts; column K holds rejected trials (``y_pred == REJECTED``)."""
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    if y_true.shape != y_pred.shape:
        raise ValueError(f"y_true {y_true.shape} and y_pred {y_pred.shape} differ in shape")
    if y_true.size and (y_true.min() < 0 or y_true.max() >= n_classes):
        raise ValueError(f"y_true must lie in 0..{n_classes - 1}")
    if y_pred.size and (y_pred.min() < REJECTED or y_pred.max() >= n_classes):
        raise ValueError(f"y_pred must lie in 0..{n_classes - 1} or be {REJECTED} (rejected)")
    cols = np.where(y_pred == REJECTED, n_classes, y_pred)
    cm = np.zeros((n_classes, n_classes + 1), dtype=np.int64)
    np.add.at(cm, (y_true, cols), 1)
    return cm


def scores_from_confusion(cm: np.ndarray) -> ClassifierScores:
    """CA, macro TPR/FPR and kappa from a (K, K) or (K, K + 1) confusion matrix."""
    cm = np.asarray(cm, dtype=float)
    k = cm.shape[0]
    if cm.shape[1] == k:
        cm = np.concatenate([cm, np.zeros((k, 1))], axis=1)
    if cm.shape != (k, k + 1):
        raise ValueError(f"confusion matrix must be (K, K) or (K, K+1), got {cm.shape}")
    n = cm.sum()
    if n == 0:
        raise ValueError("empty confusion matrix")
    tp = np.diag(cm[:, :k])
    row = cm.sum(axis=1)                  # true class counts: TP + FN
    col = cm[:, :k].sum(axis=0)           # predicted class counts: TP + FP
    fp = col - tp
    tn = n - row - fp
    negatives = fp + tn
    tpr_c = np.divide(tp, row, out=np.zeros(k), where=row > 0)              # eq. 4.13
    fpr_c = np.divide(fp, negatives, out=np.zeros(k), where=negatives > 0)  # eq. 4.14
    if k == 2:
        tpr, fpr = tpr_c[1], fpr_c[1]
    else:
        present = row > 0
        tpr, fpr = tpr_c[present].mean(), fpr_c[present].mean()
    p_a = tp.sum() / n                                 # eq. 4.12
    col_all = cm.sum(axis=0)
    row_all = np.concatenate([row, [0.0]])             # no true trial is of "rejected"
    p_e = float((row_all * col_all).sum() / n**2)      # eq. 4.16 (multi-class form)
    kappa = (p_a - p_e) / (1.0 - p_e) if p_e < 1.0 else 0.0   # eq. 4.15
    return ClassifierScores(ca=float(100.0 * p_a), tpr=float(tpr), fpr=float(fpr),
                            kappa=float(kappa))


def single_trial_seconds(predict: Callable[[Any], Any], X: Sequence, n_trials: int = 20
                         ) -> float:
    """CT of Table 4.2: median wall-clock seconds of ``predict`` on one trial at a time
    (``X[i:i + 1]``, as the online system decodes) over the first ``n_trials`` trials, after
    one warm-up call (:func:`bcirun.timing.time_calls`)."""
    trials = [X[i:i + 1] for i in range(min(n_trials, len(X)))]
    return time_calls(predict, trials, warmup=1).median_ms / 1000.0


def classifier_scores(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int
                      ) -> ClassifierScores:
    """Scores of predictions ``y_pred`` (``REJECTED`` allowed) against ``y_true``."""
    return scores_from_confusion(confusion_matrix(y_true, y_pred, n_classes))


def balanced_accuracy(cm: np.ndarray) -> float:
    """Mean over the true classes present of their recall ``cm[k, k] / row_k``, in [0, 1].

    ``cm`` is (K, K) or (K, K + 1) as in ``scores_from_confusion``; a rejected trial is an
    error of its class. For two classes this is ``(TPR + 1 - FPR) / 2`` (eqs. 4.13-4.14).
    """
    cm = np.asarray(cm, dtype=float)
    k = cm.shape[0]
    if cm.ndim != 2 or cm.shape[1] not in (k, k + 1):
        raise ValueError(f"confusion matrix must be (K, K) or (K, K+1), got {cm.shape}")
    row = cm.sum(axis=1)
    if not row.any():
        raise ValueError("empty confusion matrix")
    present = row > 0
    return float(np.mean(np.diag(cm[:, :k])[present] / row[present]))


def roc_auc(y_true: np.ndarray, target_prob: np.ndarray) -> float:
    """Area under the ROC curve of ``target_prob`` for the positive class (label 1, the
    target of P300), in [0, 1].

    The Mann-Whitney form: the probability that a random positive trial scores higher than
    a random negative one, ties counting one half. Needs both classes in ``y_true``.
    """
    y_true = np.asarray(y_true)
    score = np.asarray(target_prob, dtype=float)
    if y_true.shape != score.shape or y_true.ndim != 1:
        raise ValueError(f"y_true {y_true.shape} and target_prob {score.shape} must be equal "
                         "1-D shapes")
    if not np.isin(y_true, (0, 1)).all():
        raise ValueError("y_true must hold 0 (negative) and 1 (positive) labels only")
    if not np.isfinite(score).all():
        raise ValueError("target_prob has non-finite values")
    n_pos = int(y_true.sum())
    n_neg = y_true.size - n_pos
    if n_pos == 0 or n_neg == 0:
        raise ValueError(f"AUC needs both classes; y_true has {n_pos} positive and {n_neg} "
                         "negative trials")
    ranks = rankdata(score)                     # average ranks for ties
    return float((ranks[y_true == 1].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))
