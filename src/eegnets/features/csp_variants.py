"""CSP variants of the thesis: regularised CSP (eqs. 1.3-1.5), filter-bank CSP with
mutual-information selection (2.4.3.2, alternative ii) and magnitude-phase CSP on the analytic
signal (2.4.3.2, alternative iii, eq. 2.31).

Classical CSP with log-variance features (eqs. 1.1-1.2, 2.28-2.30) reuses
:class:`~eegnets.projections.OneVsRestCSP` and ``LogVariance``; :func:`csp_log_variance`
builds the pipeline.

All variants use the same multi-class scheme as :class:`~eegnets.projections.OneVsRestCSP`:
two classes give one CSP whose two eigenvalue ends are both kept, K > 2 classes give one CSP
per class against the rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import numpy as np
from scipy.linalg import eigh
from scipy.signal import butter, hilbert, sosfiltfilt
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.feature_selection import SelectKBest, mutual_info_classif
from sklearn.pipeline import Pipeline, make_pipeline

from eegnets.features._checks import check_epochs, check_positive
from eegnets.projections import LogVariance, OneVsRestCSP, SpatialProjection

MI_FILTER_BANK_HZ: tuple[tuple[float, float], ...] = ((8.0, 12.0), (12.0, 16.0),
                                                      (16.0, 20.0), (20.0, 24.0))
"""Four 4-Hz sub-bands covering the 8-24 Hz MI band of 2.4.3.1."""


def csp_log_variance(n_filters: int = 2, reg: float | str | None = None) -> Pipeline:
    """Classical CSP + log-variance (eqs. 1.1-1.2, 2.28-2.30): (n, C, T) -> (n, L).

    Parameters
    ----------
    n_filters : int
        Filters per class contrast (:class:`eegnets.projections.OneVsRestCSP`).
    reg : float, str or None
        MNE's covariance regularisation.

    Returns
    -------
    Pipeline
        Unfitted ``OneVsRestCSP`` + ``LogVariance``.
    """
    return make_pipeline(OneVsRestCSP(n_filters=n_filters, reg=reg, standardize=False),
                         LogVariance())


def _contrasts(y: np.ndarray, n_filters: int, n_channels: int
               ) -> tuple[np.ndarray, int]:
    """Classes to contrast against the rest and the filters kept per contrast."""
    classes = np.unique(y)
    if len(classes) < 2:
        raise ValueError(f"CSP needs at least 2 classes, got {classes.tolist()}")
    check_positive("n_filters", n_filters, integer=True)
    per_contrast = n_filters * (2 if len(classes) == 2 else 1)
    if per_contrast > n_channels:
        raise ValueError(f"n_filters={n_filters} needs {per_contrast} filters per CSP, more "
                         f"than the {n_channels} channels")
    return (classes[:1] if len(classes) == 2 else classes), per_contrast


def _alternate_ends(eigvecs: np.ndarray, n: int) -> np.ndarray:
    """Columns of ascending-eigenvalue ``eigvecs`` taken largest, smallest, 2nd largest, ...
    -> (n, C) filters."""
    c = eigvecs.shape[1]
    order = [c - 1 - i // 2 if i % 2 == 0 else i // 2 for i in range(n)]
    return eigvecs[:, order].T


def _mean_covariance(X: np.ndarray) -> np.ndarray:
    """Trace-normalised spatial covariance ``X X^H / tr`` averaged over epochs (C, C)."""
    cov = np.einsum("nct,ndt->ncd", X, X.conj())
    cov /= np.trace(cov, axis1=1, axis2=2).real[:, None, None]
    return cov.mean(axis=0)


class RegularizedCSP(SpatialProjection):
    """CSP with a quadratic penalty ``S(w) = w^T M w`` (eqs. 1.3-1.5).

    For each contrast, filters maximise ``w^T C_1 w / (w^T C_2 w + beta w^T M w)`` (eq. 1.3,
    Lagrangian 1.4) and, for the other end, ``w^T C_2 w / (w^T C_1 w + beta w^T M w)``
    (eq. 1.5): two generalised eigenproblems, each solved for its largest eigenvalues, so the
    penalty is never maximised. ``penalty=None`` takes ``M = I`` (Tikhonov-regularised CSP);
    otherwise a (C, C) symmetric positive semi-definite matrix, e.g. a channel-noise
    covariance. Covariances are trace-normalised, so ``beta`` is relative to unit trace.
    Transform gives the filtered time series (n, L, T); add ``LogVariance`` for features.

    Parameters
    ----------
    n_filters : int
        Filters per class contrast (both ends of the spectrum for two classes).
    beta : float
        Weight of the penalty, >= 0.
    penalty : ndarray, optional
        (C, C) symmetric positive semi-definite ``M``; ``None`` is the identity.
    standardize : bool
        Scale each projected component to unit variance on the training data.
    """

    def __init__(self, n_filters: int = 2, beta: float = 0.1,
                 penalty: np.ndarray | None = None, standardize: bool = False) -> None:
        super().__init__(standardize=standardize)
        self.n_filters = n_filters
        self.beta = beta
        self.penalty = penalty

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        if y is None:
            raise ValueError("RegularizedCSP needs class labels y")
        if self.beta < 0:
            raise ValueError(f"beta must be >= 0, got {self.beta}")
        n_ch = X.shape[1]
        m = np.eye(n_ch) if self.penalty is None else np.asarray(self.penalty, dtype=float)
        if m.shape != (n_ch, n_ch):
            raise ValueError(f"penalty must be a ({n_ch}, {n_ch}) matrix, got {m.shape}")
        contrasts, per_contrast = _contrasts(y, self.n_filters, n_ch)
        filters = []
        for c in contrasts:
            c1, c2 = _mean_covariance(X[y == c]), _mean_covariance(X[y != c])
            n_max = (per_contrast + 1) // 2
            # eq. 1.4: C_1 w = lambda (C_2 + beta M) w, largest lambda
            _, v1 = eigh(c1, c2 + self.beta * m)
            filters.append(v1[:, ::-1][:, :n_max].T)
            if per_contrast > n_max:
                # eq. 1.5: C_2 w = lambda (C_1 + beta M) w, largest lambda
                _, v2 = eigh(c2, c1 + self.beta * m)
                filters.append(v2[:, ::-1][:, :per_contrast - n_max].T)
        w = np.concatenate(filters)
        return w / np.linalg.norm(w, axis=1, keepdims=True), np.zeros(len(w))


class FilterBankCSP(TransformerMixin, BaseEstimator):
    """Filter-bank CSP (2.4.3.2 ii): CSP log-variance in each sub-band, then the ``k_best``
    features of highest mutual information with the class (scikit-learn's
    ``mutual_info_classif``). (n, C, T) -> (n, k_best); ``k_best=None`` keeps all
    ``n_bands x L`` features. Sub-bands: zero-phase Butterworth band-passes of ``order``.

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    bands_hz : sequence of (float, float)
        Sub-bands (low, high) in Hz; default four 4-Hz bands over 8-24 Hz.
    n_filters : int
        CSP filters per class contrast in each sub-band.
    k_best : int or None
        Features kept by mutual information; ``None`` keeps all.
    order : int
        Butterworth order of the sub-band filters.
    random_state : int or None
        Seed of the mutual-information estimate.

    Attributes
    ----------
    sos_ : list of ndarray
        Second-order sections of each sub-band filter.
    csps_ : list of OneVsRestCSP
        The fitted CSP of each sub-band.
    selector_ : SelectKBest
        The fitted feature selection.
    """

    def __init__(self, sfreq_hz: float, bands_hz: Sequence[tuple[float, float]] = MI_FILTER_BANK_HZ,
                 n_filters: int = 2, k_best: int | None = 4, order: int = 4,
                 random_state: int | None = 0) -> None:
        self.sfreq_hz = sfreq_hz
        self.bands_hz = bands_hz
        self.n_filters = n_filters
        self.k_best = k_best
        self.order = order
        self.random_state = random_state

    def _band_features(self, X: np.ndarray, fit_y: np.ndarray | None = None) -> np.ndarray:
        feats = []
        for i, sos in enumerate(self.sos_):
            Xb = sosfiltfilt(sos, X, axis=-1)
            if fit_y is not None:
                self.csps_[i].fit(Xb, fit_y)
            feats.append(np.log(self.csps_[i].transform(Xb).var(axis=2)))
        return np.concatenate(feats, axis=1)

    def fit(self, X: np.ndarray, y: np.ndarray) -> FilterBankCSP:
        X = check_epochs(X, "FilterBankCSP")
        nyquist = self.sfreq_hz / 2
        bad = [b for b in self.bands_hz if not 0 < b[0] < b[1] < nyquist]
        if bad or not self.bands_hz:
            raise ValueError(f"bands_hz must be non-empty (low, high) pairs with "
                             f"0 < low < high < {nyquist} Hz (Nyquist), got {bad or 'none'}")
        self.sos_ = [butter(self.order, band, btype="bandpass", fs=self.sfreq_hz, output="sos")
                     for band in self.bands_hz]
        self.csps_ = [OneVsRestCSP(n_filters=self.n_filters, standardize=False)
                      for _ in self.bands_hz]
        feats = self._band_features(X, fit_y=y)
        k = "all" if self.k_best is None else self.k_best
        if k != "all" and not 1 <= k <= feats.shape[1]:
            raise ValueError(f"k_best must be in 1..{feats.shape[1]} (bands x filters) or "
                             f"None, got {self.k_best}")
        score = partial(mutual_info_classif, random_state=self.random_state)
        self.selector_ = SelectKBest(score, k=k).fit(feats, y)
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        return self.selector_.transform(self._band_features(check_epochs(X, "FilterBankCSP")))


class MagnitudePhaseCSP(TransformerMixin, BaseEstimator):
    """Magnitude-phase CSP (2.4.3.2 iii, eq. 2.31): CSP on the analytic signal.

    Each channel is replaced by its analytic signal ``z = x + j H{x}`` (Hilbert transform),
    whose complex covariances ``C* = Z Z^H`` keep the *phase* relations between channels that
    the real covariances of eq. 2.30 discard. Eq. 2.31 is stationary at
    ``C_1* w = lambda C_2* w``; both matrices are Hermitian positive definite, so this is a
    Hermitian generalised eigenproblem with real eigenvalues, solved directly (LAPACK via
    ``scipy.linalg.eigh``) in place of the SSVD, non-linear PCA and conformal mapping of the
    thesis' reference [179]. Filters from both ends of the spectrum as in classical CSP.
    Features: ``log(mean |w^H z|^2)``, the log-power of the complex projection (the complex
    analogue of eq. 2.30's log-variance). (n, C, T) -> (n, L).

    Parameters
    ----------
    n_filters : int
        Filters per class contrast, half from each end of the spectrum.
    """

    def __init__(self, n_filters: int = 2) -> None:
        self.n_filters = n_filters

    def fit(self, X: np.ndarray, y: np.ndarray) -> MagnitudePhaseCSP:
        Z = hilbert(check_epochs(X, "MagnitudePhaseCSP"), axis=-1)
        contrasts, per_contrast = _contrasts(np.asarray(y), self.n_filters, Z.shape[1])
        filters = []
        for c in contrasts:
            _, vecs = eigh(_mean_covariance(Z[y == c]), _mean_covariance(Z[y != c]))
            filters.append(_alternate_ends(vecs, per_contrast))
        self.filters_ = np.concatenate(filters)   # (L, C) complex
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        Z = hilbert(check_epochs(X, "MagnitudePhaseCSP"), axis=-1)
        if Z.shape[1] != self.filters_.shape[1]:
            raise ValueError(f"MagnitudePhaseCSP was fitted on {self.filters_.shape[1]} "
                             f"channels, got {Z.shape[1]}")
        proj = np.einsum("lc,nct->nlt", self.filters_.conj(), Z)
        return np.log(np.mean(np.abs(proj) ** 2, axis=2))
