"""Spatial projections fitted on training epochs only (thesis 4.3.1): one-vs-rest CSP,
``Y = W X`` (eq. 4.1; binary CSP of eqs. 2.28-2.30 solved by MNE's generalised eigenvalue
decomposition), and PCA, ``S = P X`` (eq. 4.2). Both keep the projected *time series*, which
is what the CNN of Fig. 4.2 reads.

Every projection is linear, ``Z = W X + b`` with ``W`` (L, C) and ``b`` (L,), so a fitted
projection is stored in a decoder checkpoint as two arrays. With ``standardize=True`` the
rows of ``W`` are scaled so that each component has unit variance on the training data (the
CNN then sees inputs of unit scale whatever the amplifier's units).
"""

from __future__ import annotations

import mne
import numpy as np
from mne.decoding import CSP
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.decomposition import PCA
from sklearn.utils import Tags


def _check_epochs(X: np.ndarray, name: str) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 3:
        raise ValueError(f"{name} expects epochs of shape (n_epochs, n_channels, n_times), "
                         f"got {X.shape}")
    return X


class SpatialProjection(TransformerMixin, BaseEstimator):
    """Base of linear spatial projections; subclasses implement ``_fit_filters``.

    Parameters
    ----------
    standardize : bool
        Scale each projected component to unit variance on the training data.

    Attributes
    ----------
    filters_ : ndarray
        (L, C) spatial filters.
    offset_ : ndarray
        (L,) offsets added after filtering.
    """

    def __init__(self, standardize: bool = True) -> None:
        self.standardize = standardize

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> SpatialProjection:
        X = _check_epochs(X, type(self).__name__)
        self.filters_, self.offset_ = self._fit_filters(X, y)
        if self.standardize:
            scale = self._apply(X).std(axis=(0, 2))
            scale[scale == 0] = 1.0
            self.filters_ = self.filters_ / scale[:, None]
            self.offset_ = self.offset_ / scale
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        """(n, C, T) epochs -> (n, L, T) projected time series."""
        X = _check_epochs(X, type(self).__name__)
        if X.shape[1] != self.filters_.shape[1]:
            raise ValueError(f"{type(self).__name__} was fitted on {self.filters_.shape[1]} "
                             f"channels, got {X.shape[1]}")
        return self._apply(X)

    def _apply(self, X: np.ndarray) -> np.ndarray:
        return np.einsum("lc,nct->nlt", self.filters_, X) + self.offset_[None, :, None]

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


class OneVsRestCSP(SpatialProjection):
    """Multi-class CSP, one binary CSP per class against the rest (4.3.1.1).

    For each class, ``n_filters`` filters of its CSP against the rest, taken alternately
    from both ends of the generalised eigenvalue spectrum (MNE's
    ``component_order="alternate"``): first the direction of maximal variance ratio of
    eq. 2.30 for the class, then of minimal, and so on. With two classes the single CSP's
    two ends serve both. ``reg`` is MNE's covariance regularisation (``None``, a shrinkage
    float, or ``"ledoit_wolf"``, ...). L = n_filters x K.

    Parameters
    ----------
    n_filters : int
        Filters per class (per CSP end for two classes).
    reg : float, str or None
        MNE's covariance regularisation.
    standardize : bool
        Scale each projected component to unit variance on the training data.
    """

    def __init__(self, n_filters: int = 2, reg: float | str | None = None,
                 standardize: bool = True) -> None:
        super().__init__(standardize=standardize)
        self.n_filters = n_filters
        self.reg = reg

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        if y is None:
            raise ValueError("OneVsRestCSP needs class labels y")
        classes = np.unique(y)
        if len(classes) < 2:
            raise ValueError(f"OneVsRestCSP needs at least 2 classes, got {classes.tolist()}")
        if self.n_filters < 1:
            raise ValueError(f"n_filters must be >= 1, got {self.n_filters}")
        # two classes: one CSP holds both contrasts (its two ends), so it gives all
        # 2 x n_filters filters; more classes: one CSP per class against the rest
        contrasts = classes[:1] if len(classes) == 2 else classes
        per_contrast = self.n_filters * (2 if len(classes) == 2 else 1)
        if per_contrast > X.shape[1]:
            raise ValueError(f"n_filters={self.n_filters} per class needs {per_contrast} "
                             f"filters per CSP, more than the {X.shape[1]} channels")
        filters = []
        with mne.utils.use_log_level("error"):
            for c in contrasts:
                csp = CSP(n_components=per_contrast, reg=self.reg, log=None,
                          transform_into="csp_space", component_order="alternate")
                # label 0 = class c, so the first "alternate" filter maximises its variance
                csp.fit(X, (y != c).astype(int))
                filters.append(csp.filters_[:per_contrast])
        w = np.concatenate(filters)
        return w, np.zeros(len(w))


class SpatialPCA(SpatialProjection):
    """PCA over channels (eq. 4.2): the K leading eigenvectors of a channel covariance.

    ``fit_on="evoked"`` (default) takes the covariance of the class-average waveforms (the
    time courses of the averaged target and non-target ERPs, concatenated), so that the
    eigenvectors span the channels' *evoked* activity: 4.3.1.2 asks for the eigenvectors
    "that contain the most information for P300 responses". ``fit_on="epochs"`` pools every
    sample of every training epoch, the textbook PCA; on EEG its leading components follow
    the largest background activity (blinks, alpha), not the ERP. Channel means are removed.

    Parameters
    ----------
    n_components : int
        Leading eigenvectors kept (K).
    fit_on : {"evoked", "epochs"}
        Covariance of the class-average waveforms, or of every training sample.
    standardize : bool
        Scale each projected component to unit variance on the training data.
    """

    def __init__(self, n_components: int = 2, fit_on: str = "evoked",
                 standardize: bool = True) -> None:
        super().__init__(standardize=standardize)
        self.n_components = n_components
        self.fit_on = fit_on

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        if not 1 <= self.n_components <= X.shape[1]:
            raise ValueError(f"n_components must be in 1..{X.shape[1]} (channels), got "
                             f"{self.n_components}")
        if self.fit_on == "evoked":
            if y is None:
                raise ValueError("SpatialPCA(fit_on='evoked') needs class labels y")
            X = np.stack([X[y == c].mean(axis=0) for c in np.unique(y)])
        elif self.fit_on != "epochs":
            raise ValueError(f"fit_on must be one of 'evoked', 'epochs', got {self.fit_on!r}")
        samples = X.transpose(0, 2, 1).reshape(-1, X.shape[1])
        pca = PCA(n_components=self.n_components).fit(samples)
        return pca.components_, -pca.components_ @ pca.mean_


class IdentityProjection(SpatialProjection):
    """No projection: the CNN reads the filtered channels (the plain "CNN" row of Table 4.1).

    Parameters
    ----------
    standardize : bool
        Scale each channel to unit variance on the training data.
    """

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(X.shape[1]), np.zeros(X.shape[1])


class LogVariance(TransformerMixin, BaseEstimator):
    """(n, L, T) projected epochs -> (n, L) log-variance features (eqs. 1.2, 2.30).

    Stateless, and tagged so: a pipeline ending in it counts as fitted once its other
    steps are (scikit-learn checks a pipeline's last step)."""

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        return tags

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> LogVariance:
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        return np.log(_check_epochs(X, "LogVariance").var(axis=2))
