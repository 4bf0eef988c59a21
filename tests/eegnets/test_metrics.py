"""CA, TPR, FPR and kappa (eqs. 4.12-4.16) on hand-computed confusion matrices."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import cohen_kappa_score, recall_score

from eegnets.metrics import REJECTED, classifier_scores, confusion_matrix, scores_from_confusion


def test_binary_hand_computed():
    # rows: true (nontarget, target); TN=45 FP=5 / FN=10 TP=40
    s = scores_from_confusion(np.array([[45, 5], [10, 40]]))
    assert s.ca == pytest.approx(85.0)
    assert s.tpr == pytest.approx(0.8)            # 40 / 50
    assert s.fpr == pytest.approx(0.1)            # 5 / 50
    # eq. 4.16: p_e = ((TN+FP)(TN+FN) + (FN+TP)(FP+TP)) / N^2 = (50*55 + 50*45) / 100^2
    assert s.kappa == pytest.approx((0.85 - 0.5) / 0.5)


def test_three_class_hand_computed():
    cm = np.array([[8, 1, 1], [2, 6, 2], [0, 0, 10]])
    s = scores_from_confusion(cm)
    assert s.ca == pytest.approx(80.0)
    assert s.tpr == pytest.approx((0.8 + 0.6 + 1.0) / 3)
    # FPR per class: FP / (N - row): (2/20, 1/20, 3/20)
    assert s.fpr == pytest.approx((0.1 + 0.05 + 0.15) / 3)
    p_e = (10 * 10 + 10 * 7 + 10 * 13) / 900
    assert s.kappa == pytest.approx((0.8 - p_e) / (1 - p_e))


def test_rejected_trials_count_as_errors():
    y_true = np.array([0, 0, 1, 1, 2, 2])
    y_pred = np.array([0, REJECTED, 1, 1, REJECTED, 2])
    cm = confusion_matrix(y_true, y_pred, 3)
    assert cm.shape == (3, 4) and cm[:, 3].tolist() == [1, 0, 1]
    s = scores_from_confusion(cm)
    assert s.ca == pytest.approx(100 * 4 / 6)
    assert s.fpr == pytest.approx(0.0)            # a rejection is nobody's false positive


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_against_scikit_learn(seed):
    rng = np.random.default_rng(seed)
    y_true = rng.integers(0, 3, 300)
    y_pred = np.where(rng.random(300) < 0.6, y_true, rng.integers(-1, 3, 300))
    s = classifier_scores(y_true, y_pred, 3)
    assert s.kappa == pytest.approx(cohen_kappa_score(y_true, y_pred))
    assert s.tpr == pytest.approx(recall_score(y_true, y_pred, labels=[0, 1, 2],
                                               average="macro"))
    assert s.ca == pytest.approx(100 * np.mean(y_true == y_pred))


def test_bad_labels_are_reported():
    with pytest.raises(ValueError, match="y_true"):
        confusion_matrix(np.array([0, 3]), np.array([0, 1]), 3)
    with pytest.raises(ValueError, match="y_pred"):
        confusion_matrix(np.array([0, 1]), np.array([0, -2]), 3)
    with pytest.raises(ValueError, match="shape"):
        confusion_matrix(np.array([0, 1]), np.array([0]), 3)
    with pytest.raises(ValueError, match="empty"):
        scores_from_confusion(np.zeros((2, 2)))


def test_single_trial_seconds_times_one_trial_per_call():
    import time

    from eegnets.metrics import single_trial_seconds

    calls: list[int] = []

    def predict(batch):
        calls.append(len(batch))
        time.sleep(0.002)

    ct = single_trial_seconds(predict, list(range(50)), n_trials=5)
    assert calls == [1] * 6            # one warm-up, then five single trials
    assert 0.002 <= ct < 0.5
