"""SSVEP spectra, CCA and the single-peak detector on sinusoids in noise (O1, O2)."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.features import CCAClassifier, CCAFeatures, SinglePeakDetector, SpectralPowerFeatures
from eegnets.features.ssvep import harmonic_grid_hz, sine_cosine_references, yule_walker_psd

FS = 200.0
STIMULI = (7.0, 10.0, 12.0)


def ssvep_epochs(freqs_hz, n_times=400, snr=0.5, seed=0):
    """Two channels: a sinusoid at each epoch's frequency (0: none) plus its 2nd harmonic at
    half amplitude, random phase, in unit white noise; ``snr`` = sinusoid amplitude."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_times) / FS
    X = rng.standard_normal((len(freqs_hz), 2, n_times))
    for i, f in enumerate(freqs_hz):
        if f:
            phase = rng.uniform(0, 2 * np.pi, size=(2, 1))
            X[i] += snr * (np.sin(2 * np.pi * f * t + phase)
                           + 0.5 * np.sin(4 * np.pi * f * t + 2 * phase))
    return X


def test_grid_and_feature_count_is_198_for_both_methods():
    grid = harmonic_grid_hz(STIMULI, 3, 0.5, 0.1)
    assert len(grid) == 99                     # 3 stimuli x 3 harmonics x 11 bins
    np.testing.assert_allclose(grid[:11], np.linspace(6.5, 7.5, 11))
    np.testing.assert_allclose(grid[-11:], np.linspace(35.5, 36.5, 11))
    X = ssvep_epochs([10.0, 0.0, 7.0])
    for method in ("ar", "welch"):
        feats = SpectralPowerFeatures(FS, method=method).fit_transform(X)
        assert feats.shape == (3, 198)
        assert np.isfinite(feats).all()


@pytest.mark.parametrize("method", ["ar", "welch"])
def test_spectral_peak_at_the_stimulus(method):
    X = ssvep_epochs([10.0] * 5 + [12.0] * 5, snr=1.0)
    spf = SpectralPowerFeatures(FS, method=method).fit(X)
    feats = spf.transform(X).reshape(10, 2, 99)
    peak_hz = spf.freqs_hz_[np.argmax(feats.mean(axis=1), axis=1)]
    np.testing.assert_allclose(peak_hz[:5], 10.0, atol=0.31)
    np.testing.assert_allclose(peak_hz[5:], 12.0, atol=0.31)


def test_yule_walker_psd_of_a_known_ar1_process():
    """AR(1) y(n) = 0.5 y(n-1) + e: PSD = s2 / |1 - 0.5 e^-jw|^2 / fs."""
    from scipy.signal import lfilter
    e = np.random.default_rng(0).standard_normal((1, 100000))
    y = lfilter([1.0], [1.0, -0.5], e)
    f = np.array([1.0, 25.0, 50.0, 99.0])
    psd = yule_walker_psd(y, f, FS, order=1)[0]
    expected = 1.0 / np.abs(1 - 0.5 * np.exp(-2j * np.pi * f / FS)) ** 2 / FS
    np.testing.assert_allclose(psd, expected, rtol=0.03)


def test_references_are_sines_and_cosines_of_the_harmonics():
    ref = sine_cosine_references(10.0, 2, 200, FS)
    assert ref.shape == (4, 200)
    t = np.arange(1, 201) / FS
    np.testing.assert_allclose(ref[0], np.sin(2 * np.pi * 10 * t), atol=1e-12)
    np.testing.assert_allclose(ref[3], np.cos(2 * np.pi * 20 * t), atol=1e-12)


def test_cca_picks_the_stimulus_frequency_in_noise():
    freqs = [7.0, 10.0, 12.0] * 6
    X = ssvep_epochs(freqs, snr=0.4, seed=1)
    y = np.array([STIMULI.index(f) for f in freqs])
    rho = CCAFeatures(FS).fit_transform(X)
    assert rho.shape == (18, 3) and ((rho >= 0) & (rho <= 1)).all()
    clf = CCAClassifier(FS).fit(X, y)
    assert clf.score(X, y) > 0.9
    with pytest.raises(ValueError, match="maps labels to stimulus_hz"):
        CCAClassifier(FS).fit(X[:12], y[:12] % 2)


def test_single_peak_detector_detects_and_rejects():
    freqs = [7.0, 10.0, 12.0] * 6
    y = np.array([STIMULI.index(f) for f in freqs])
    X = ssvep_epochs(freqs, snr=0.8, seed=2)
    det = SinglePeakDetector(FS).fit(X, y)
    assert np.mean(det.predict(X) == y) > 0.9
    noise = ssvep_epochs([0.0] * 30, seed=3)
    assert np.mean(det.predict(noise) == -1) > 0.6       # no single dominant peak


def test_snr_peak_finds_the_stimulus_that_raw_power_misses_under_1_over_f():
    """Brown (1/f^2) noise puts more raw power at 7 Hz than a 12 Hz SSVEP adds at 12 Hz;
    the neighbour-normalised peak still picks 12 Hz, and rejects pure noise."""
    rng = np.random.default_rng(4)
    n, n_times = 30, 800                                # 4 s epochs
    brown = np.cumsum(rng.standard_normal((n, 2, n_times)), axis=-1)
    brown -= brown.mean(axis=-1, keepdims=True)
    t = np.arange(n_times) / FS
    X = brown + 0.7 * np.sin(2 * np.pi * 12.0 * t + rng.uniform(0, 2 * np.pi, (n, 2, 1)))
    y = np.tile([0, 1, 2], n // 3)                     # labels only fix the class order
    raw = SinglePeakDetector(FS, min_peak_ratio=1.0).fit(X, y)
    snr = SinglePeakDetector(FS, min_peak_ratio=1.0, peak="snr").fit(X, y)
    assert np.mean(raw.predict(X) == 0) > 0.9          # the raw peak says 7 Hz
    assert np.mean(snr.predict(X) == 2) > 0.9          # the SNR says 12 Hz
    assert np.mean(SinglePeakDetector(FS, peak="snr").fit(X, y).predict(brown) == -1) > 0.5
    with pytest.raises(ValueError, match="peak must be one of"):
        SinglePeakDetector(FS, peak="ratio").fit(X, y)


def test_baseline_peak_sees_a_stimulus_under_a_stronger_rhythm():
    """A 10 Hz rhythm 3x the SSVEP amplitude in every trial wins the raw peak for all; divided
    by the training trials' mean spectrum each stimulus stands out in its own bins."""
    freqs = [7.0, 10.0, 12.0] * 10
    y = np.array([STIMULI.index(f) for f in freqs])
    X = ssvep_epochs(freqs, n_times=600, snr=0.5, seed=5)
    t = np.arange(600) / FS
    rng = np.random.default_rng(6)
    X += 1.5 * np.sin(2 * np.pi * 10.0 * t + rng.uniform(0, 2 * np.pi, (len(freqs), 2, 1)))
    raw = SinglePeakDetector(FS, min_peak_ratio=1.0).fit(X, y)
    base = SinglePeakDetector(FS, min_peak_ratio=1.0, peak="baseline").fit(X, y)
    assert np.mean(raw.predict(X) == 1) > 0.9          # the 10 Hz rhythm wins every trial
    assert np.mean(base.predict(X) == y) > 0.8
    held_out = ssvep_epochs(freqs, n_times=600, snr=0.5, seed=7)
    held_out += 1.5 * np.sin(2 * np.pi * 10.0 * t + rng.uniform(0, 2 * np.pi, (30, 2, 1)))
    assert np.mean(base.predict(held_out) == y) > 0.8  # the baseline is learnt, not peeked


def test_spectral_features_argument_errors():
    X = ssvep_epochs([7.0])
    with pytest.raises(ValueError, match="method must be one of 'ar', 'welch', got 'fft'"):
        SpectralPowerFeatures(FS, method="fft").fit(X)
    with pytest.raises(ValueError, match="Nyquist"):
        SpectralPowerFeatures(60.0).fit(X)
