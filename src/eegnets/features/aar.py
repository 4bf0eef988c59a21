"""Adaptive autoregressive (AAR) coefficients (2.4.4.2 for P300, 3.3.2 for ErrP).

Each channel is modelled sample by sample as ``y(n) = -sum_k a_k(n) y(n-k) + e(n)``
(eq. 2.21 with time-varying coefficients); ``a(n)`` is tracked by recursive least squares
(RLS, forgetting factor ``1 - update_coefficient``; thesis: 0.008) or by least mean squares
(LMS, step ``update_coefficient``; thesis: 0.0006). Each epoch channel is scaled to unit
variance first, so the LMS step does not depend on the amplifier's units.

Window averaging (2.4.4.2): the p x T coefficient trajectory is averaged over consecutive
windows of ``window_s`` (50 ms = 10 samples at 200 Hz). With ``pool_coefficients=True`` the
window mean is taken over the p coefficients too, as in the thesis' count: a 2-s, 200-Hz
epoch gives 6 x 400 = 2400 values, averaged 60 at a time into 40 features per electrode.
``window_s=None`` keeps every coefficient at every sample (the 6 x 200 = 1200 ErrP features
of 3.3.2).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from eegnets.features._checks import check_choice, check_epochs, check_positive

AAR_METHODS: tuple[str, ...] = ("rls", "lms")
THESIS_UPDATE_COEFFICIENT = {"rls": 0.008, "lms": 0.0006}


def aar_coefficients(signals: np.ndarray, order: int = 6, method: str = "rls",
                     update_coefficient: float | None = None) -> np.ndarray:
    """Track AAR coefficients of each row of ``signals`` (B, T) -> (B, T, order), in the sign
    convention of eq. 2.21 (``a_k``, so that ``1 + sum a_k z^-k`` whitens the signal)."""
    check_choice("method", method, AAR_METHODS)
    check_positive("order", order, integer=True)
    uc = THESIS_UPDATE_COEFFICIENT[method] if update_coefficient is None else update_coefficient
    if not 0 < uc < 1:
        raise ValueError(f"update_coefficient must be in (0, 1), got {uc}")
    y = np.asarray(signals, dtype=np.float64)
    y = y / np.maximum(y.std(axis=-1, keepdims=True), np.finfo(float).tiny)
    n_rows, n_times = y.shape
    phi = np.zeros((n_rows, order))                  # predictor: y(n) ~ phi . past
    p_mat = np.broadcast_to(np.eye(order), (n_rows, order, order)).copy()
    forget = 1.0 - uc
    past = np.zeros((n_rows, order))                 # y(n-1), ..., y(n-order)
    out = np.empty((n_rows, n_times, order))
    for t in range(n_times):
        err = y[:, t] - np.einsum("bk,bk->b", phi, past)
        if method == "rls":
            p_past = np.einsum("bij,bj->bi", p_mat, past)
            gain = p_past / (forget + np.einsum("bi,bi->b", past, p_past))[:, None]
            p_mat = (p_mat - np.einsum("bi,bj->bij", gain, p_past)) / forget
        else:
            gain = uc * past
        phi = phi + gain * err[:, None]
        out[:, t] = -phi                              # eq. 2.21 sign: a_k = -phi_k
        past = np.concatenate([y[:, t:t + 1], past[:, :-1]], axis=1)
    return out


class AARFeatures(TransformerMixin, BaseEstimator):
    """AAR coefficients with window averaging (2.4.4.2): (n, C, T) -> (n, C W) with
    ``pool_coefficients``, else (n, C W order); W = T // window samples (``window_s=None``:
    W = T, no averaging). ``update_coefficient=None`` takes the thesis' value for ``method``.

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz (converts ``window_s`` to samples).
    order : int
        AR model order.
    method : {"rls", "lms"}
        Adaptive estimator of the coefficients.
    update_coefficient : float, optional
        Forgetting / step size in (0, 1); ``None`` takes the thesis' value for ``method``.
    window_s : float or None
        Averaging window in seconds; ``None`` keeps every sample.
    pool_coefficients : bool
        Average over the AR coefficients too (one value per window and channel).
    """

    def __init__(self, sfreq_hz: float = 200.0, order: int = 6, method: str = "rls",
                 update_coefficient: float | None = None, window_s: float | None = 0.05,
                 pool_coefficients: bool = True) -> None:
        self.sfreq_hz = sfreq_hz
        self.order = order
        self.method = method
        self.update_coefficient = update_coefficient
        self.window_s = window_s
        self.pool_coefficients = pool_coefficients

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> AARFeatures:
        X = check_epochs(X, "AARFeatures")
        check_choice("method", self.method, AAR_METHODS)
        self.window_samples_ = (1 if self.window_s is None
                                else int(round(self.window_s * self.sfreq_hz)))
        if not 1 <= self.window_samples_ <= X.shape[-1]:
            raise ValueError(f"window_s={self.window_s} s gives {self.window_samples_} samples "
                             f"at {self.sfreq_hz} Hz; it must be 1..{X.shape[-1]} samples")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = check_epochs(X, "AARFeatures")
        n, c, t = X.shape
        coef = aar_coefficients(X.reshape(n * c, t), self.order, self.method,
                                self.update_coefficient)
        w = self.window_samples_
        n_win = t // w
        coef = coef[:, :n_win * w].reshape(n * c, n_win, w, self.order)
        axes = (2, 3) if self.pool_coefficients else 2
        return coef.mean(axis=axes).reshape(n, -1)
