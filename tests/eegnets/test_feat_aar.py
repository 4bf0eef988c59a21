"""AAR coefficients track a known AR(2) process; window averaging gives the thesis' counts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from eegnets.features import AARFeatures, aar_coefficients

# y(n) = 1.2 y(n-1) - 0.6 y(n-2) + e(n): in eq. 2.21's convention a = (-1.2, 0.6)
A_TRUE = np.array([-1.2, 0.6])


def _ar2(n_times, n_rows=1, seed=0):
    e = np.random.default_rng(seed).standard_normal((n_rows, n_times))
    return lfilter([1.0], np.r_[1.0, A_TRUE], e, axis=-1) * 1e-5       # volts


def test_rls_converges_to_the_ar2_coefficients():
    coef = aar_coefficients(_ar2(3000, n_rows=20), order=6, method="rls")
    assert coef.shape == (20, 3000, 6)
    est = coef[:, -1500:].mean(axis=1)           # well after the 1/0.008 = 125-sample memory
    truth = np.r_[A_TRUE, np.zeros(4)]
    np.testing.assert_allclose(est, np.tile(truth, (20, 1)), atol=0.2)   # every row
    np.testing.assert_allclose(est.mean(axis=0), truth, atol=0.03)       # unbiased


def test_lms_converges_slowly_with_the_thesis_step():
    coef = aar_coefficients(_ar2(30000), order=2, method="lms")
    np.testing.assert_allclose(coef[0, -3000:].mean(axis=0), A_TRUE, atol=0.1)
    # with mu = 0.0006 the first 200 samples have barely moved from zero
    assert np.abs(coef[0, 199]).max() < 0.3


def test_window_averaging_gives_the_thesis_feature_counts():
    X = _ar2(400, n_rows=6).reshape(2, 3, 400)          # 2 s at 200 Hz, Fz/Cz/Pz
    pooled = AARFeatures(sfreq_hz=200.0).fit_transform(X)
    assert pooled.shape == (2, 120)                     # 40 per electrode (2.4.4.2)
    per_coef = AARFeatures(sfreq_hz=200.0, pool_coefficients=False).fit_transform(X)
    assert per_coef.shape == (2, 3 * 40 * 6)
    # pooling is the mean of the 6 per-coefficient window means
    np.testing.assert_allclose(pooled, per_coef.reshape(2, 120, 6).mean(axis=2))
    errp = AARFeatures(method="lms", window_s=None, pool_coefficients=False)
    assert errp.fit_transform(X[:, :1, :200]).shape == (2, 1200)    # 3.3.2


def test_aar_argument_errors():
    X = _ar2(100, n_rows=2).reshape(1, 2, 100)
    with pytest.raises(ValueError, match="method must be one of 'rls', 'lms', got 'lsm'"):
        AARFeatures(method="lsm").fit(X)
    with pytest.raises(ValueError, match="update_coefficient must be in"):
        aar_coefficients(X[0], update_coefficient=1.5)
    with pytest.raises(ValueError, match="window_s=2.0 s gives 400 samples"):
        AARFeatures(window_s=2.0).fit(X)
