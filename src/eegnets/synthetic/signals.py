"""Building blocks of synthetic EEG: coloured noise, narrow-band rhythms, slow envelopes,
a volume-conduction lead field and blink waveforms. All return arrays in arbitrary units
(unit standard deviation unless stated) so that callers scale them to microvolts.
"""

from __future__ import annotations

import numpy as np
from scipy import signal


def pink_noise(n_signals: int, n_samples: int, rng: np.random.Generator,
               exponent: float = 1.0) -> np.ndarray:
    """(n_signals, n_samples) noise with power spectral density ~ 1/f**exponent, unit std."""
    spectrum = rng.standard_normal((n_signals, n_samples // 2 + 1)) + 1j * rng.standard_normal(
        (n_signals, n_samples // 2 + 1))
    freqs = np.arange(n_samples // 2 + 1, dtype=float)
    freqs[0] = 1.0
    spectrum /= freqs ** (exponent / 2.0)
    spectrum[:, 0] = 0.0
    noise = np.fft.irfft(spectrum, n=n_samples, axis=-1)
    return noise / noise.std(axis=-1, keepdims=True)


def narrowband(n_samples: int, sfreq: float, band_hz: tuple[float, float],
               rng: np.random.Generator) -> np.ndarray:
    """(n_samples,) white noise band-passed (zero phase, 4th-order Butterworth), unit std."""
    sos = signal.butter(4, band_hz, btype="bandpass", fs=sfreq, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(n_samples))
    return x / x.std()


def slow_envelope(n_samples: int, sfreq: float, rng: np.random.Generator,
                  timescale_s: float, spread: float) -> np.ndarray:
    """Positive, slowly varying gain with median 1: exp(spread * low-passed unit noise).

    Models the non-stationarity of ongoing rhythms (waxing and waning over ``timescale_s``).
    """
    sos = signal.butter(2, 1.0 / timescale_s, btype="lowpass", fs=sfreq, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(n_samples))
    return np.exp(spread * x / x.std())


def lead_field(source_pos_m: np.ndarray, channel_pos_m: np.ndarray,
               width_m: float) -> np.ndarray:
    """(n_channels, n_sources) Gaussian volume-conduction weights exp(-d^2 / (2 width^2))."""
    d2 = ((channel_pos_m[:, None, :] - source_pos_m[None, :, :]) ** 2).sum(-1)
    return np.exp(-d2 / (2.0 * width_m**2))


def random_scalp_points(n_points: int, rng: np.random.Generator,
                        radius_m: float = 0.085) -> np.ndarray:
    """(n_points, 3) points spread over the upper hemisphere of a sphere (cortex-like)."""
    v = rng.standard_normal((n_points, 3))
    v[:, 2] = np.abs(v[:, 2]) + 0.3
    return radius_m * v / np.linalg.norm(v, axis=1, keepdims=True)


def ramp_window(n_samples: int, start: int, stop: int, ramp: int) -> np.ndarray:
    """(n_samples,) 0..1 window equal to 1 on [start, stop) with raised-cosine ramps."""
    w = np.zeros(n_samples)
    start, stop = max(start, 0), min(stop, n_samples)
    if stop <= start:
        return w
    w[start:stop] = 1.0
    ramp = max(1, min(ramp, (stop - start) // 2))
    rise = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, ramp))
    w[start:start + ramp] = rise
    w[stop - ramp:stop] = rise[::-1]
    return w


def gaussian_pulse(times_s: np.ndarray, centre_s: float, width_s: float) -> np.ndarray:
    """exp(-(t - centre)^2 / (2 width^2)), peak 1 at ``centre_s``."""
    return np.exp(-((times_s - centre_s) ** 2) / (2.0 * width_s**2))
