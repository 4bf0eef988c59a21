"""Preprocessing of the thesis: common average reference (2.4.1) and IIR band-pass filters
(MI 8-24 Hz, 4.3.1.1; P300 Chebyshev type I 1-10 Hz, 4.3.1.2).

Filters are designed by MNE (``mne.filter.create_filter``, second-order sections) and
applied either causally (``phase="forward"``: what an online decoder can do on a stream,
and the default, so that offline training sees the same signal as the online system) or
zero-phase offline. ``StreamingFilter`` applies the same causal filter chunk by chunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import mne
import numpy as np
from scipy import signal

_FTYPES = ("butter", "cheby1", "cheby2", "ellip")


@dataclass(frozen=True)
class BandpassSpec:
    """An IIR band-pass: edges in Hz, scipy filter type, order of the analogue prototype
    (scipy's N; the band-pass has order 2N), pass-band ripple ``rp_db`` and stop-band
    attenuation ``rs_db`` where the type uses them, and whether it runs causally."""

    l_freq: float
    h_freq: float
    ftype: str = "butter"
    order: int = 4
    rp_db: float = 1.0
    rs_db: float = 60.0
    causal: bool = True

    def __post_init__(self) -> None:
        if self.ftype not in _FTYPES:
            raise ValueError(f"ftype must be one of {_FTYPES}, got {self.ftype!r}")
        if not 0 < self.l_freq < self.h_freq:
            raise ValueError(f"need 0 < l_freq < h_freq, got {self.l_freq}, {self.h_freq}")

    def iir_params(self) -> dict:
        params = {"order": self.order, "ftype": self.ftype, "output": "sos"}
        if self.ftype in ("cheby1", "ellip"):
            params["rp"] = self.rp_db
        if self.ftype in ("cheby2", "ellip"):
            params["rs"] = self.rs_db
        return params

    @property
    def phase(self) -> str:
        return "forward" if self.causal else "zero"

    def sos(self, sfreq: float) -> np.ndarray:
        """Second-order sections for sampling rate ``sfreq`` (Hz), designed by MNE."""
        if self.h_freq >= sfreq / 2:
            raise ValueError(f"h_freq {self.h_freq} Hz must be below Nyquist ({sfreq / 2} Hz)")
        params = mne.filter.create_filter(None, sfreq, self.l_freq, self.h_freq, method="iir",
                                          iir_params=self.iir_params(), phase=self.phase,
                                          verbose="error")
        return params["sos"]


def common_average_reference(data: np.ndarray) -> np.ndarray:
    """Subtract the sample-wise mean over channels (2.4.1); ``data`` is (..., C, T)."""
    return data - data.mean(axis=-2, keepdims=True)


def preprocess_raw(raw: mne.io.BaseRaw, band: BandpassSpec) -> mne.io.BaseRaw:
    """CAR over all EEG channels of ``raw`` then the band-pass; returns a filtered copy."""
    out = raw.copy().load_data(verbose="error")
    out.set_eeg_reference("average", projection=False, verbose="error")
    out.filter(band.l_freq, band.h_freq, method="iir", iir_params=band.iir_params(),
               phase=band.phase, picks="eeg", verbose="error")
    return out


class StreamingFilter:
    """Causal CAR + band-pass on consecutive chunks of a stream, keeping filter state.

    Feeding a recording chunk by chunk gives the same samples as ``preprocess_raw`` with a
    causal ``band`` on the whole recording (up to float rounding).
    """

    def __init__(self, band: BandpassSpec, sfreq: float, n_channels: int) -> None:
        if not band.causal:
            raise ValueError("a streaming filter must be causal: set causal=True")
        self._sos = band.sos(sfreq)
        self._zi = np.zeros((self._sos.shape[0], n_channels, 2))
        self.n_channels = n_channels

    def __call__(self, chunk: np.ndarray) -> np.ndarray:
        """Filter a (n_channels, n_samples) chunk; returns an array of the same shape."""
        if chunk.ndim != 2 or chunk.shape[0] != self.n_channels:
            raise ValueError(f"chunk must be ({self.n_channels}, n_samples), got {chunk.shape}")
        out, self._zi = signal.sosfilt(self._sos, common_average_reference(chunk), axis=-1,
                                       zi=self._zi)
        return out
