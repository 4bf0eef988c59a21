"""scikit-learn's own estimator checks for the feature-matrix estimators."""

from __future__ import annotations

from sklearn.utils.estimator_checks import parametrize_with_checks

from eegnets.classifiers import GeneralType2FuzzyClassifier, IntervalType2FuzzyClassifier
from eegnets.features import SWLDA, MRMRSelector, PSOSelector

# one-sample fits fail by design with messages naming the real constraint (too few trials
# per class, fewer than two classes), not with scikit-learn's wording
ONE_SAMPLE = {"check_fit2d_1sample": "fails with a message naming this estimator's constraint"}


@parametrize_with_checks(
    [MRMRSelector(n_features=1), PSOSelector(n_features=1, n_particles=5, n_iterations=5),
     SWLDA(), IntervalType2FuzzyClassifier(n_subsets=1), GeneralType2FuzzyClassifier(n_subsets=1)],
    expected_failed_checks=lambda est: ONE_SAMPLE,
)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
