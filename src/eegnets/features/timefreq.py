"""Time and time-frequency features per channel (1.6.1.2, 2.2.2; the STFT and DWT rows of
Table 4.1): Hjorth parameters, discrete-wavelet sub-band log-energies (PyWavelets) and
short-time Fourier log-power maps (``scipy.signal.stft``).

Every transformer maps epochs (n, C, T) to features; 2-D outputs are ordered channel-major
(all features of channel 0, then channel 1, ...).
"""

from __future__ import annotations

import numpy as np
import pywt
from scipy.signal import stft
from sklearn.base import BaseEstimator, TransformerMixin

from eegnets.features._checks import check_epochs, check_positive

_EPS = np.finfo(float).tiny


class HjorthFeatures(TransformerMixin, BaseEstimator):
    """Hjorth activity, mobility and complexity per channel -> (n, 3 C).

    activity = var(x); mobility = sqrt(var(x') / var(x)); complexity = mobility(x') /
    mobility(x); derivatives are first differences, so mobility is in radians per sample
    (a sinusoid of frequency f sampled at fs has mobility 2 sin(pi f / fs) ~ 2 pi f / fs and
    complexity 1). ``log_activity`` takes the log of the activity (scale-free for classifiers).

    Parameters
    ----------
    log_activity : bool
        Return ``log(activity)`` in place of the activity.
    """

    def __init__(self, log_activity: bool = False) -> None:
        self.log_activity = log_activity

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> HjorthFeatures:
        check_epochs(X, "HjorthFeatures")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = check_epochs(X, "HjorthFeatures")
        d1 = np.diff(X, axis=-1)
        d2 = np.diff(d1, axis=-1)
        var0, var1, var2 = X.var(axis=-1), d1.var(axis=-1), d2.var(axis=-1)
        mobility = np.sqrt(var1 / np.maximum(var0, _EPS))
        complexity = np.sqrt(var2 / np.maximum(var1, _EPS)) / np.maximum(mobility, _EPS)
        activity = np.log(np.maximum(var0, _EPS)) if self.log_activity else var0
        return np.stack([activity, mobility, complexity], axis=-1).reshape(len(X), -1)


class DWTFeatures(TransformerMixin, BaseEstimator):
    """Discrete wavelet transform sub-band log-energies per channel -> (n, C (level + 1)).

    ``pywt.wavedec`` with ``wavelet`` (default Daubechies-4) to ``level`` (None: the deepest
    level PyWavelets allows for T). Per channel the features are, from the coarsest
    approximation A_level through the details D_level ... D_1, ``log(mean(c^2))`` of each
    sub-band's coefficients. At sampling rate fs, D_j spans about fs/2^(j+1)..fs/2^j Hz.

    Parameters
    ----------
    wavelet : str
        A PyWavelets wavelet name.
    level : int or None
        Decomposition level; ``None`` takes the deepest one PyWavelets allows.
    """

    def __init__(self, wavelet: str = "db4", level: int | None = 4) -> None:
        self.wavelet = wavelet
        self.level = level

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> DWTFeatures:
        X = check_epochs(X, "DWTFeatures")
        if self.wavelet not in pywt.wavelist(kind="discrete"):
            raise ValueError(f"wavelet must be one of pywt.wavelist(kind='discrete'), got "
                             f"{self.wavelet!r}")
        max_level = pywt.dwt_max_level(X.shape[-1], self.wavelet)
        self.level_ = max_level if self.level is None else self.level
        if not 1 <= self.level_ <= max_level:
            raise ValueError(f"level must be in 1..{max_level} for {X.shape[-1]} samples and "
                             f"wavelet {self.wavelet!r}, got {self.level}")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = check_epochs(X, "DWTFeatures")
        coeffs = pywt.wavedec(X, self.wavelet, level=self.level_, axis=-1)
        energy = np.stack([np.mean(c ** 2, axis=-1) for c in coeffs], axis=-1)
        return np.log(np.maximum(energy, _EPS)).reshape(len(X), -1)


class STFTFeatures(TransformerMixin, BaseEstimator):
    """Short-time Fourier log-power in a band: (n, C, T) -> (n, C, F, W) time-frequency maps
    (the STFT + CNN input of Table 4.1), or (n, C F W) with ``flatten=True``.

    Hann windows of ``window_s`` seconds with ``overlap`` (fraction), ``scipy.signal.stft``;
    keeps the bins with ``band_hz[0] <= f <= band_hz[1]``. Fitted: ``freqs_hz_`` (F,).

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    window_s : float
        Hann window length in seconds.
    overlap : float
        Overlap of consecutive windows, a fraction in [0, 1).
    band_hz : (float, float)
        Frequency band kept, in Hz.
    flatten : bool
        Return (n, C F W) vectors in place of (n, C, F, W) maps.
    """

    def __init__(self, sfreq_hz: float, window_s: float = 0.5, overlap: float = 0.5,
                 band_hz: tuple[float, float] = (8.0, 24.0), flatten: bool = True) -> None:
        self.sfreq_hz = sfreq_hz
        self.window_s = window_s
        self.overlap = overlap
        self.band_hz = band_hz
        self.flatten = flatten

    def _stft(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nperseg = int(round(self.window_s * self.sfreq_hz))
        freqs, _, spec = stft(X, fs=self.sfreq_hz, window="hann", nperseg=nperseg,
                              noverlap=int(round(self.overlap * nperseg)), axis=-1)
        return freqs, spec

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> STFTFeatures:
        X = check_epochs(X, "STFTFeatures")
        check_positive("sfreq_hz", self.sfreq_hz)
        check_positive("window_s", self.window_s)
        if not 0 <= self.overlap < 1:
            raise ValueError(f"overlap must be in [0, 1), got {self.overlap}")
        if int(round(self.window_s * self.sfreq_hz)) > X.shape[-1]:
            raise ValueError(f"window_s={self.window_s} s is longer than the epochs "
                             f"({X.shape[-1] / self.sfreq_hz} s)")
        freqs, _ = self._stft(X[:1])
        self.keep_ = (freqs >= self.band_hz[0]) & (freqs <= self.band_hz[1])
        if not self.keep_.any():
            raise ValueError(f"band_hz={self.band_hz} holds no STFT bin (resolution "
                             f"{freqs[1]:.3g} Hz)")
        self.freqs_hz_ = freqs[self.keep_]
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        _, spec = self._stft(check_epochs(X, "STFTFeatures"))
        power = np.log(np.maximum(np.abs(spec[:, :, self.keep_]) ** 2, _EPS))
        return power.reshape(len(X), -1) if self.flatten else power
