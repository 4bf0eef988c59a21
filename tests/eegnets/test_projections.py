"""CSP and PCA on data with known structure."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.projections import IdentityProjection, LogVariance, OneVsRestCSP, SpatialPCA
from eegnets.reference import csp_lda


def _planted(n_trials=80, n_chans=6, n_times=200, seed=0, mixing=None):
    """Class 1 trials carry a source with 9x the variance (3x the amplitude) of class 0;
    every other source is identical in distribution. Returns X, y and the mixing matrix."""
    rng = np.random.default_rng(seed)
    if mixing is None:
        mixing = np.random.default_rng(seed + 100).standard_normal((n_chans, n_chans))
    y = np.repeat([0, 1], n_trials // 2)
    s = rng.standard_normal((n_trials, n_chans, n_times))
    s[y == 1, 0] *= 3.0
    return np.einsum("cs,nst->nct", mixing, s), y, mixing


def test_csp_recovers_the_planted_source():
    X, y, mixing = _planted()
    csp = OneVsRestCSP(n_filters=1, standardize=False).fit(X, y)
    w = csp.filters_                     # two classes -> one binary CSP, both ends: (2, C)
    assert w.shape == (2, 6)
    # The unmixing W A of the filter with the extreme variance ratio selects source 0 only
    gain = np.abs(w @ mixing)
    best = np.argmax(gain[:, 0] / np.linalg.norm(gain, axis=1))
    assert gain[best, 0] / np.linalg.norm(gain[best]) > 0.98


def test_csp_on_known_diagonal_covariances():
    """Channel-space covariances diag(4,1,1) vs diag(1,1,1): the filter is the first axis."""
    rng = np.random.default_rng(2)
    X = rng.standard_normal((200, 3, 400))
    y = np.repeat([0, 1], 100)
    X[y == 0, 0] *= 2.0
    w = OneVsRestCSP(n_filters=1, standardize=False).fit(X, y).filters_[0]
    assert abs(w[0]) / np.linalg.norm(w) > 0.99


def test_one_vs_rest_gives_filters_per_class_and_unit_variance():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((90, 6, 100))
    y = np.repeat([0, 1, 2], 30)
    for c in range(3):
        X[y == c, c] *= 3.0
    csp = OneVsRestCSP(n_filters=2).fit(X, y)
    Z = csp.transform(X)
    assert Z.shape == (90, 6, 100)
    np.testing.assert_allclose(Z.std(axis=(0, 2)), 1.0, rtol=1e-6)
    np.testing.assert_allclose(Z, np.einsum("lc,nct->nlt", csp.filters_, X), atol=1e-9)


def test_pca_finds_the_leading_eigenvector():
    rng = np.random.default_rng(4)
    cov = np.diag([9.0, 4.0, 1.0])
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    X = np.einsum("ij,njt->nit", q @ np.sqrt(cov), rng.standard_normal((50, 3, 400))) + 5.0
    pca = SpatialPCA(n_components=2, fit_on="epochs", standardize=False).fit(X)
    assert abs(pca.filters_[0] @ q[:, 0]) > 0.99
    assert abs(pca.filters_[1] @ q[:, 1]) > 0.98
    Z = pca.transform(X)       # S = P (X - mean): the offset removes the channel means
    np.testing.assert_allclose(Z.mean(axis=(0, 2)), 0.0, atol=0.05)


def test_evoked_pca_follows_the_erp_not_the_noise():
    """Large noise on channel 0, an evoked response on channel 2 of class 1 trials: PCA of
    the epochs picks the noise channel, PCA of the class averages picks the ERP channel."""
    rng = np.random.default_rng(5)
    X = rng.standard_normal((800, 3, 100)) * np.array([10.0, 1.0, 1.0])[None, :, None]
    y = np.repeat([0, 1], 400)
    X[y == 1, 2] += 3.0 * np.hanning(100)
    w_epochs = SpatialPCA(1, fit_on="epochs", standardize=False).fit(X, y).filters_[0]
    w_evoked = SpatialPCA(1, fit_on="evoked", standardize=False).fit(X, y).filters_[0]
    assert abs(w_epochs[0]) > 0.99
    assert abs(w_evoked[2]) > 0.95


def test_identity_and_log_variance():
    X = np.random.default_rng(6).standard_normal((4, 3, 50))
    ident = IdentityProjection(standardize=False).fit(X)
    np.testing.assert_allclose(ident.transform(X), X)
    np.testing.assert_allclose(LogVariance().transform(X), np.log(X.var(axis=2)))


def test_projection_errors_name_the_problem():
    X = np.zeros((4, 3, 10))
    with pytest.raises(ValueError, match="labels"):
        OneVsRestCSP().fit(X)
    with pytest.raises(ValueError, match="at least 2 classes"):
        OneVsRestCSP().fit(X, np.zeros(4))
    with pytest.raises(ValueError, match="n_components"):
        SpatialPCA(n_components=5).fit(X, np.array([0, 0, 1, 1]))
    with pytest.raises(ValueError, match="fitted on 3 channels"):
        IdentityProjection().fit(X).transform(np.zeros((2, 4, 10)))
    with pytest.raises(ValueError, match=r"\(n_epochs, n_channels, n_times\)"):
        IdentityProjection().fit(np.zeros((3, 10)))


def test_csp_lda_separates_planted_classes():
    X, y, mixing = _planted(n_trials=120, seed=7)
    Xt, yt, _ = _planted(n_trials=60, seed=8, mixing=mixing)
    assert csp_lda(n_filters=1).fit(X, y).score(Xt, yt) > 0.9
