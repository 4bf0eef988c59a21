"""CSP variants on data where the discriminative source, band or phase is planted."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, hilbert, sosfiltfilt
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.model_selection import cross_val_score
from sklearn.pipeline import make_pipeline

from eegnets.features import (
    FilterBankCSP,
    MagnitudePhaseCSP,
    RegularizedCSP,
    csp_log_variance,
)
from eegnets.projections import LogVariance

FS = 200.0


def _planted(n_trials=80, n_chans=6, n_times=200, seed=0):
    """Class 1 trials carry a source with 3x the amplitude; mixed into every channel."""
    rng = np.random.default_rng(seed)
    mixing = np.random.default_rng(seed + 100).standard_normal((n_chans, n_chans))
    y = np.repeat([0, 1], n_trials // 2)
    s = rng.standard_normal((n_trials, n_chans, n_times))
    s[y == 1, 0] *= 3.0
    return np.einsum("cs,nst->nct", mixing, s), y, mixing


def test_csp_log_variance_pipeline_separates_planted_variance():
    X, y, _ = _planted()
    feats = csp_log_variance(n_filters=1).fit(X, y).transform(X)
    assert feats.shape == (80, 2)
    assert cross_val_score(LinearDiscriminantAnalysis(), feats, y, cv=5).mean() > 0.95


def test_regularized_csp_without_penalty_recovers_the_source():
    X, y, mixing = _planted()
    w = RegularizedCSP(n_filters=1, beta=0.0).fit(X, y).filters_
    assert w.shape == (2, 6)
    gain = np.abs(w @ mixing)
    # eq. 1.5's end (C_2 over C_1) holds the class-1 source: its filter isolates source 0
    assert gain[1, 0] / np.linalg.norm(gain[1]) > 0.98


def test_regularized_csp_large_beta_tends_to_the_top_eigenvector_of_c1():
    """beta -> inf in eq. 1.3 with M = I: max w'C1 w / (beta w'w) is C1's top eigenvector."""
    X, y, _ = _planted(seed=3)
    w = RegularizedCSP(n_filters=1, beta=1e8).fit(X, y).filters_[0]
    cov = np.einsum("nct,ndt->ncd", X[y == 0], X[y == 0])
    c1 = (cov / np.trace(cov, axis1=1, axis2=2)[:, None, None]).mean(axis=0)
    top = np.linalg.eigh(c1)[1][:, -1]
    assert abs(w @ top) > 0.999


def test_regularized_csp_multiclass_and_penalty_checks():
    rng = np.random.default_rng(1)
    X = rng.standard_normal((60, 5, 100))
    y = np.repeat([0, 1, 2], 20)
    csp = RegularizedCSP(n_filters=2, beta=0.1).fit(X, y)
    assert csp.filters_.shape == (6, 5)
    assert make_pipeline(csp, LogVariance()).transform(X).shape == (60, 6)
    with pytest.raises(ValueError, match=r"penalty must be a \(5, 5\) matrix"):
        RegularizedCSP(penalty=np.eye(3)).fit(X, y)
    with pytest.raises(ValueError, match="beta must be >= 0"):
        RegularizedCSP(beta=-1.0).fit(X, y)


def _band_noise(rng, shape, band):
    sos = butter(4, band, btype="bandpass", fs=FS, output="sos")
    return sosfiltfilt(sos, rng.standard_normal(shape), axis=-1)


def test_filter_bank_csp_selects_the_discriminative_band():
    """Classes differ only by a 20-24 Hz source's power: MI selection picks that band."""
    rng = np.random.default_rng(0)
    n, c, t = 80, 4, 400
    y = np.repeat([0, 1], n // 2)
    X = rng.standard_normal((n, c, t))
    src = _band_noise(rng, (n, t), (20.5, 23.5)) * np.where(y == 1, 4.0, 1.0)[:, None]
    X += np.outer(np.ones(1), [1.0, 0.5, -0.3, 0.2])[0][None, :, None] * src[:, None, :]
    fb = FilterBankCSP(FS, n_filters=1, k_best=1).fit(X, y)
    # band 4 (20-24 Hz) gives features 6, 7; its best one has by far the highest MI
    assert np.flatnonzero(fb.selector_.get_support())[0] in {6, 7}
    scores = fb.selector_.scores_
    assert scores[6:].max() > 3 * scores[:6].max()
    feats = fb.transform(X)
    assert feats.shape == (n, 1)
    assert LinearDiscriminantAnalysis().fit(feats, y).score(feats, y) > 0.9


def test_filter_bank_csp_rejects_bad_bands():
    X = np.random.default_rng(0).standard_normal((10, 4, 200))
    y = np.repeat([0, 1], 5)
    with pytest.raises(ValueError, match="bands_hz must be"):
        FilterBankCSP(FS, bands_hz=[(30.0, 120.0)]).fit(X, y)
    with pytest.raises(ValueError, match="k_best must be in 1..8"):
        FilterBankCSP(FS, n_filters=1, k_best=9).fit(X, y)


def _phase_planted(n=120, t=400, seed=0):
    """Channel 1 leads channel 0 by +90 deg in class 0 and lags by 90 deg in class 1: the
    real covariances of the classes are equal, only the phase differs."""
    rng = np.random.default_rng(seed)
    y = np.repeat([0, 1], n // 2)
    a = hilbert(_band_noise(rng, (n, t), (9.0, 13.0)), axis=-1)
    sign = np.where(y == 0, 1.0, -1.0)[:, None]
    X = np.stack([a.real, sign * a.imag, np.zeros((n, t))], axis=1)
    X += 0.3 * a.real.std() * rng.standard_normal(X.shape)
    return X, y


def test_magnitude_phase_csp_sees_phase_that_classical_csp_cannot():
    X, y = _phase_planted()
    lda = LinearDiscriminantAnalysis()
    classical = cross_val_score(make_pipeline(csp_log_variance(n_filters=1), lda), X, y, cv=4)
    mpcsp = cross_val_score(make_pipeline(MagnitudePhaseCSP(n_filters=1), lda), X, y, cv=4)
    assert mpcsp.mean() > 0.95
    assert classical.mean() < 0.75
    feats = MagnitudePhaseCSP(n_filters=1).fit(X, y)
    assert feats.filters_.shape == (2, 3) and np.iscomplexobj(feats.filters_)
    assert feats.transform(X).shape == (120, 2)
