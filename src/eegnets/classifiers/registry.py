"""The classifiers of the thesis' comparisons (1.6.1.4; Tables 3.1, 4.1) by name: the
standard ones from scikit-learn, plus SWLDA and the type-2 fuzzy classifiers; each behind a
``StandardScaler`` by default (features in volts or log-power have arbitrary scales; the
scaler is fitted on the training fold only, inside the pipeline)."""

from __future__ import annotations

from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.discriminant_analysis import (
    LinearDiscriminantAnalysis,
    QuadraticDiscriminantAnalysis,
)
from sklearn.naive_bayes import GaussianNB
from sklearn.neighbors import KNeighborsClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from eegnets.classifiers.fuzzy import GeneralType2FuzzyClassifier, IntervalType2FuzzyClassifier
from eegnets.features.selection import SWLDA

CLASSIFIERS: dict[str, Callable[..., BaseEstimator]] = {
    "lsvm": lambda **kw: SVC(**{"kernel": "linear", **kw}),
    "rbf_svm": lambda **kw: SVC(**{"kernel": "rbf", "gamma": "scale", **kw}),
    "lda": LinearDiscriminantAnalysis,
    "qda": lambda **kw: QuadraticDiscriminantAnalysis(**{"reg_param": 0.1, **kw}),
    "knn": lambda **kw: KNeighborsClassifier(**{"n_neighbors": 5, **kw}),
    # back-propagation neural network (BPNN): one hidden layer, trained by Adam
    "mlp": lambda **kw: MLPClassifier(**{"hidden_layer_sizes": (32,), "max_iter": 1000,
                                         "random_state": 0, **kw}),
    "naive_bayes": GaussianNB,
    "swlda": SWLDA,
    "it2fs": IntervalType2FuzzyClassifier,
    "gt2fs": GeneralType2FuzzyClassifier,
}


def make_classifier(name: str, scale: bool = True, **params) -> Pipeline | BaseEstimator:
    """A fresh classifier by name.

    Parameters
    ----------
    name : str
        One of :data:`CLASSIFIERS` (``lsvm``, ``rbf_svm``, ``lda``, ``qda``, ``knn``,
        ``mlp``, ``naive_bayes``, ``swlda``, ``it2fs``, ``gt2fs``).
    scale : bool
        Precede the classifier by a ``StandardScaler``.
    **params
        Passed to the estimator, over the registry's defaults.

    Returns
    -------
    Pipeline or BaseEstimator
        Unfitted; a pipeline when ``scale``.
    """
    if name not in CLASSIFIERS:
        raise ValueError(f"name must be one of {', '.join(map(repr, CLASSIFIERS))}, "
                         f"got {name!r}")
    estimator = CLASSIFIERS[name](**params)
    return make_pipeline(StandardScaler(), estimator) if scale else estimator
