"""Reference decoders: CSP + LDA, used to calibrate and sanity-check the synthetic data, and
the public decoders (not in the thesis) that the comparison tables run beside the thesis'
rows, from optional packages (``pip install -e '.[reference]'``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.covariance import oas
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


def _spd_apply(C: np.ndarray, fn: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``fn`` applied to the eigenvalues of the symmetric (..., C, C) matrices ``C``."""
    w, v = np.linalg.eigh(C)
    return (v * fn(w)[..., None, :]) @ np.swapaxes(v, -1, -2)


def oas_covariances(X: np.ndarray) -> np.ndarray:
    """(n, C, T) epochs -> (n, C, C) OAS-shrunk covariances (pyRiemann's ``Covariances("oas")``
    computes the same estimate)."""
    return np.stack([oas(x.T, assume_centered=False)[0] for x in np.asarray(X, np.float64)])


def riemannian_mean(C: np.ndarray, n_iter: int = 50, tol: float = 1e-9) -> np.ndarray:
    """Affine-invariant (Karcher) mean of (n, C, C) SPD matrices by the fixed-point
    iteration ``M <- M^½ expm(mean_i logm(M^-½ C_i M^-½)) M^½``, started at the arithmetic
    mean."""
    M = C.mean(axis=0)
    for _ in range(n_iter):
        half, inv_half = _spd_apply(M, np.sqrt), _spd_apply(M, lambda w: 1.0 / np.sqrt(w))
        step = _spd_apply(inv_half @ C @ inv_half, np.log).mean(axis=0)
        M = half @ _spd_apply(step, np.exp) @ half
        if np.linalg.norm(step) < tol:
            break
    return M


class TangentSpace(TransformerMixin, BaseEstimator):
    """(n, C, C) SPD matrices -> (n, C(C+1)/2) tangent vectors at their Riemannian mean:
    ``upper(logm(M^-½ C M^-½))`` with off-diagonal terms weighted by sqrt(2), as pyRiemann's
    ``TangentSpace(metric="riemann")``; the mean ``M`` is fitted on the training trials.

    Attributes
    ----------
    reference_ : ndarray
        (C, C) Riemannian mean of the training matrices.
    """

    def fit(self, C: np.ndarray, y: np.ndarray | None = None) -> TangentSpace:
        self.reference_ = riemannian_mean(np.asarray(C, np.float64))
        return self

    def transform(self, C: np.ndarray) -> np.ndarray:
        inv_half = _spd_apply(self.reference_, lambda w: 1.0 / np.sqrt(w))
        L = _spd_apply(inv_half @ np.asarray(C, np.float64) @ inv_half, np.log)
        rows, cols = np.triu_indices(L.shape[-1])
        weight = np.where(rows == cols, 1.0, np.sqrt(2.0))
        return L[:, rows, cols] * weight


class OASCovariances(TransformerMixin, BaseEstimator):
    """(n, C, T) epochs -> (n, C, C) OAS covariances (:func:`oas_covariances`); stateless."""

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> OASCovariances:
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        return oas_covariances(X)


def tangent_space_lr() -> Pipeline:
    """The pyRiemann MI pipeline of :func:`riemann` without pyRiemann: OAS covariances ->
    tangent space at the training trials' Riemannian mean -> logistic regression.

    Returns
    -------
    Pipeline
        Unfitted.
    """
    return make_pipeline(OASCovariances(), TangentSpace(), LogisticRegression(max_iter=1000))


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
        ``make(epochs)`` -> an unfitted pipeline (pyRiemann is imported when it is called).
    """
    def make(e: SubjectEpochs) -> BaseEstimator:
        from pyriemann.estimation import Covariances, XdawnCovariances
        from pyriemann.tangentspace import TangentSpace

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
