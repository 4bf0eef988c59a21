"""ERD/ERS ground truth (2.2.2, eq. 2.1; 3.3.1): keep the trials whose band-power trace
stays within ``n_sigma`` standard deviations of the class-average trace at every sample.

Optional labelling step before training: the kept trials of a class are its "true"
instances; :func:`erd_ers_trace` gives the traces (band power of already band-passed epochs,
smoothed, in percent of a reference interval as in Fig. 2.23's %ERD).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from eegnets.features._checks import check_epochs, check_positive


def erd_ers_trace(X: np.ndarray, sfreq_hz: float, smoothing_s: float = 0.25,
                  reference_s: tuple[float, float] | None = None) -> np.ndarray:
    """Band-power traces of band-passed epochs (n, C, T) -> (n, C, T): ``x^2`` smoothed by a
    moving average of ``smoothing_s``; with ``reference_s`` = (start, stop) in seconds from
    the epoch start, expressed as %ERD = 100 (P - R) / R, R the mean power in the interval."""
    X = check_epochs(X, "erd_ers_trace")
    check_positive("smoothing_s", smoothing_s)
    width = max(1, int(round(smoothing_s * sfreq_hz)))
    power = uniform_filter1d(X ** 2, size=width, axis=-1, mode="nearest")
    if reference_s is None:
        return power
    start, stop = (int(round(s * sfreq_hz)) for s in reference_s)
    if not 0 <= start < stop <= X.shape[-1]:
        raise ValueError(f"reference_s={reference_s} must lie within the epoch "
                         f"(0..{X.shape[-1] / sfreq_hz} s) with start < stop")
    ref = power[..., start:stop].mean(axis=-1, keepdims=True)
    return 100.0 * (power - ref) / ref


def erd_ers_consistent(traces: np.ndarray, n_sigma: float = 3.0) -> np.ndarray:
    """Eq. 2.1: ``|x_i^j - Av_i| / sigma_i <= n_sigma`` for all samples i (and channels) of
    trial j, with Av and sigma the mean and standard deviation over trials -> (n,) bool.
    ``traces``: (n, T) or (n, C, T) of one class."""
    traces = np.asarray(traces, dtype=np.float64)
    if traces.ndim not in (2, 3) or len(traces) < 2:
        raise ValueError(f"traces must be (n, T) or (n, C, T) with n >= 2, got {traces.shape}")
    check_positive("n_sigma", n_sigma)
    sigma = traces.std(axis=0)
    z = np.abs(traces - traces.mean(axis=0)) / np.where(sigma > 0, sigma, np.inf)
    return np.all(z.reshape(len(traces), -1) <= n_sigma, axis=1)


def erd_ers_ground_truth(traces: np.ndarray, y: np.ndarray, n_sigma: float = 3.0
                         ) -> np.ndarray:
    """Apply eq. 2.1 within each class of ``y`` -> (n,) bool mask of the trials to train on."""
    y = np.asarray(y)
    keep = np.zeros(len(y), dtype=bool)
    for c in np.unique(y):
        keep[y == c] = erd_ers_consistent(traces[y == c], n_sigma)
    return keep
