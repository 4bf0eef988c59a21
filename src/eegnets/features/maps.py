"""Feature maps for the CNN (Fig. 4.2) of the "features + CNN" rows of Table 4.1: the CNN
reads (n, L, T) maps, L rows (channels x bands) by T time steps."""

from __future__ import annotations

import numpy as np
import pywt
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils import Tags


class FlattenMaps(TransformerMixin, BaseEstimator):
    """(n, C, F, W) time-frequency maps (``STFTFeatures(flatten=False)``) -> (n, C F, W).

    Stateless: ``fit`` learns nothing.
    """

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> FlattenMaps:
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X)
        if X.ndim != 4:
            raise ValueError(f"expects (n, channels, freqs, windows) maps, got {X.shape}")
        return X.reshape(X.shape[0], -1, X.shape[-1])

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        return tags


class WaveletMaps(TransformerMixin, BaseEstimator):
    """Stationary (undecimated) wavelet transform, so that every level keeps the epoch's
    time axis: (n, C, T) -> (n, C x level, T') detail coefficients of levels 1..``level``,
    T' = T cropped to a multiple of 2**level (PyWavelets ``swt``).

    Parameters
    ----------
    wavelet : str
        A PyWavelets wavelet name.
    level : int
        Decomposition levels; the details of levels 1..level are kept.
    """

    def __init__(self, wavelet: str = "db4", level: int = 3) -> None:
        self.wavelet = wavelet
        self.level = level

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> WaveletMaps:
        if self.wavelet not in pywt.wavelist(kind="discrete"):
            raise ValueError(f"wavelet must be a discrete PyWavelets name, got {self.wavelet!r}")
        if not isinstance(self.level, int | np.integer) or self.level < 1:
            raise ValueError(f"level must be a positive integer, got {self.level!r}")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.ndim != 3:
            raise ValueError(f"expects epochs (n, channels, times), got {X.shape}")
        t = X.shape[-1] - X.shape[-1] % 2**self.level
        if t < 2**self.level:
            raise ValueError(f"epochs of {X.shape[-1]} samples are too short for level "
                             f"{self.level}")
        coeffs = pywt.swt(X[..., :t], self.wavelet, level=self.level, axis=-1)
        # swt lists the coarsest level first; rows go from level 1 (finest) to ``level``
        details = np.stack([d for _, d in coeffs[::-1]], axis=2)    # (n, C, level, T')
        return details.reshape(X.shape[0], -1, t)
