"""Raw-sample ERP features: each epoch's band-passed samples, decimated, as one vector (the
usual input of SWLDA and linear classifiers of P300, thesis 1.6.1.2 / Table 4.1)."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin


class DecimatedSamples(TransformerMixin, BaseEstimator):
    """(n, C, T) epochs -> (n, C * ceil(T / step)) by keeping every ``step``-th sample
    (after the 1-10 Hz band-pass, 200 Hz data keep their information at 40 Hz: step 5).

    Parameters
    ----------
    step : int
        Keep every ``step``-th sample (no anti-alias filter: band-pass the epochs first).
    """

    def __init__(self, step: int = 5) -> None:
        self.step = step

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> DecimatedSamples:
        if not isinstance(self.step, int | np.integer) or self.step < 1:
            raise ValueError(f"step must be a positive integer, got {self.step!r}")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X)
        if X.ndim != 3:
            raise ValueError(f"expects epochs (n_epochs, n_channels, n_times), got {X.shape}")
        return X[:, :, :: self.step].reshape(len(X), -1)
