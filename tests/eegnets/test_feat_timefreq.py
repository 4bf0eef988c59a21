"""Hjorth, DWT and STFT features of sinusoids, whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.features import DWTFeatures, HjorthFeatures, STFTFeatures

FS = 200.0


def _sine(freq_hz, amplitude=2.0, n_times=4000, n_epochs=1, n_chans=1):
    t = np.arange(n_times) / FS
    return np.broadcast_to(amplitude * np.sin(2 * np.pi * freq_hz * t),
                           (n_epochs, n_chans, n_times)).copy()


@pytest.mark.parametrize("freq_hz", [5.0, 10.0, 23.0])
def test_hjorth_of_a_pure_sinusoid(freq_hz):
    feats = HjorthFeatures().fit_transform(_sine(freq_hz))
    activity, mobility, complexity = feats[0]
    assert activity == pytest.approx(2.0 ** 2 / 2, rel=1e-2)           # var = A^2 / 2
    # first differences: mobility = 2 sin(pi f / fs), ~ 2 pi f / fs for f << fs
    assert mobility == pytest.approx(2 * np.sin(np.pi * freq_hz / FS), rel=1e-3)
    assert mobility == pytest.approx(2 * np.pi * freq_hz / FS, rel=0.03)   # f <= fs / 8
    assert complexity == pytest.approx(1.0, abs=1e-2)


def test_hjorth_of_white_noise_and_layout():
    X = np.random.default_rng(0).standard_normal((3, 2, 20000))
    feats = HjorthFeatures(log_activity=True).fit_transform(X)
    assert feats.shape == (3, 6)
    # white noise: var(diff) = 2 var -> mobility sqrt(2); var(diff2) = 6 var -> sqrt(3)/sqrt(2)
    np.testing.assert_allclose(feats[:, [1, 4]], np.sqrt(2), rtol=0.02)
    np.testing.assert_allclose(feats[:, [2, 5]], np.sqrt(3) / np.sqrt(2), rtol=0.02)
    np.testing.assert_allclose(feats[:, [0, 3]], 0.0, atol=0.05)


def test_dwt_energy_lands_in_the_sinusoids_sub_band():
    # D2 spans fs/8..fs/4 = 25-50 Hz at 200 Hz; features are [A4, D4, D3, D2, D1]
    feats = DWTFeatures(level=4).fit_transform(_sine(37.5, n_chans=2, n_epochs=2))
    assert feats.shape == (2, 10)
    assert np.argmax(feats[0, :5]) == 3 and np.argmax(feats[0, 5:]) == 3
    low = DWTFeatures(level=4).fit_transform(_sine(3.0))
    assert np.argmax(low[0]) == 0                       # A4: below fs/32 = 6.25 Hz


def test_dwt_checks_wavelet_and_level():
    X = _sine(10.0, n_times=64)
    with pytest.raises(ValueError, match="wavelet must be one of"):
        DWTFeatures(wavelet="nope").fit(X)
    with pytest.raises(ValueError, match="level must be in 1..3"):
        DWTFeatures(level=6).fit(X)


def test_stft_peak_at_the_sinusoid_frequency():
    stft = STFTFeatures(FS, window_s=1.0, flatten=False).fit(_sine(12.0, n_times=800))
    maps = stft.transform(_sine(12.0, n_times=800, n_epochs=2, n_chans=3))
    assert maps.shape[:3] == (2, 3, len(stft.freqs_hz_))
    assert stft.freqs_hz_.min() >= 8.0 and stft.freqs_hz_.max() <= 24.0
    peak = stft.freqs_hz_[np.argmax(maps[0, 0].mean(axis=1))]
    assert peak == pytest.approx(12.0)
    flat = STFTFeatures(FS, window_s=1.0).fit_transform(_sine(12.0, n_times=800))
    assert flat.shape == (1, maps[0, 0].size)
    with pytest.raises(ValueError, match="overlap must be in"):
        STFTFeatures(FS, overlap=1.0).fit(_sine(12.0))
