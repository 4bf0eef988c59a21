"""Reference decoders: CSP + LDA, used to calibrate and sanity-check the synthetic data, and
the public decoders (not in the thesis) that the comparison tables run beside the thesis'
rows: pyRiemann's tangent space (a core dependency) and braindecode's networks (optional,
``pip install -e '.[reference]'``)."""

from __future__ import annotations

from collections.abc import Callable

from pyriemann.estimation import Covariances, XdawnCovariances
from pyriemann.tangentspace import TangentSpace
from sklearn.base import BaseEstimator
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline, make_pipeline

from eegnets.classifiers.braindecode_ref import BraindecodeClassifier
from eegnets.epochs import SubjectEpochs
from eegnets.features.csp_variants import csp_log_variance

Factory = Callable[[SubjectEpochs], BaseEstimator]
# the budget of every braindecode reference row (BraindecodeClassifier): AdamW, cosine
# learning rate, at most 60 epochs, early stopping after 15 without a lower validation loss
BRAINDECODE_BUDGET = {"max_epochs": 60, "patience": 15, "lr": 1e-3, "weight_decay": 1e-3,
                      "batch_size": 32, "val_fraction": 0.2}


def csp_lda(n_filters: int = 2) -> Pipeline:
    """One-vs-rest CSP log-variance features + LDA: the textbook MI decoder.

    Parameters
    ----------
    n_filters : int
        CSP filters per class contrast.

    Returns
    -------
    Pipeline
        Unfitted.
    """
    return make_pipeline(csp_log_variance(n_filters=n_filters), LinearDiscriminantAnalysis())


def riemann(signal: str) -> Factory:
    """pyRiemann: covariances (xDAWN-filtered, 2 filters per class, for P300; OAS
    shrinkage) -> tangent space -> logistic regression (class-balanced for P300).

    Parameters
    ----------
    signal : {"MI", "P300"}
        The paradigm the decoder is for.

    Returns
    -------
    callable
        ``make(epochs)`` -> an unfitted pipeline.
    """
    def make(e: SubjectEpochs) -> BaseEstimator:
        cov = Covariances("oas") if signal == "MI" else XdawnCovariances(nfilter=2,
                                                                          estimator="oas")
        return make_pipeline(cov, TangentSpace(), LogisticRegression(
            max_iter=1000, class_weight="balanced" if signal == "P300" else None))
    return make


def braindecode_net(model: str, signal: str) -> Factory:
    """A braindecode network trained with ``BRAINDECODE_BUDGET`` (class-balanced loss for
    P300) on the preprocessed epochs of the signal's paradigm.

    Parameters
    ----------
    model : str
        A network of ``braindecode.models``.
    signal : {"MI", "P300"}
        The paradigm the decoder is for.

    Returns
    -------
    callable
        ``make(epochs)`` -> an unfitted
    :class:`eegnets.classifiers.braindecode_ref.BraindecodeClassifier`.
    """
    return lambda e: BraindecodeClassifier(
        model, sfreq_hz=e.sfreq, class_weight="balanced" if signal == "P300" else None,
        **BRAINDECODE_BUDGET)
