"""CAR and the band-pass filters, offline and streaming."""

from __future__ import annotations

import mne
import numpy as np
import pytest
from scipy import signal

from eegnets.preprocessing import (
    BandpassSpec,
    StreamingFilter,
    common_average_reference,
    preprocess_raw,
)

MI_BAND = BandpassSpec(8.0, 24.0, "ellip", 3)
P300_BAND = BandpassSpec(1.0, 10.0, "cheby1", 4, rp_db=0.5)


def _raw(data: np.ndarray, sfreq: float = 200.0) -> mne.io.RawArray:
    info = mne.create_info([f"E{i}" for i in range(len(data))], sfreq, "eeg")
    return mne.io.RawArray(data, info, verbose="error")


def test_car_removes_the_common_mode():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((5, 100)) + 3.0 * rng.standard_normal(100)
    y = common_average_reference(x)
    np.testing.assert_allclose(y.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(y, x - x.mean(axis=0), atol=1e-12)


@pytest.mark.parametrize(("band", "passed_hz", "stopped_hz"),
                         [(MI_BAND, (10.0, 20.0), (2.0, 40.0)),
                          (P300_BAND, (3.0, 6.0), (0.2, 25.0))])
def test_bandpass_passes_its_band_and_stops_the_rest(band, passed_hz, stopped_hz):
    sos = band.sos(200.0)
    _, h = signal.sosfreqz(sos, worN=[*passed_hz, *stopped_hz], fs=200.0)
    gain = np.abs(h)
    assert np.all(gain[:2] > 0.85)   # within the 1 dB / 0.5 dB ripple
    assert np.all(gain[2:] < 0.1)


def test_streaming_filter_matches_offline_causal_filter():
    rng = np.random.default_rng(1)
    data = rng.standard_normal((4, 2000)) * 1e-5
    offline = preprocess_raw(_raw(data), MI_BAND).get_data()
    stream = StreamingFilter(MI_BAND, 200.0, 4)
    chunks = [stream(data[:, i:i + 37]) for i in range(0, 2000, 37)]
    np.testing.assert_allclose(np.concatenate(chunks, axis=1), offline, rtol=1e-6, atol=1e-12)


def test_zero_phase_option_does_not_delay():
    t = np.arange(2000) / 200.0
    burst = np.sin(2 * np.pi * 12 * t) * np.exp(-((t - 5.0) ** 2) / 0.1)
    data = np.vstack([burst, np.zeros_like(burst)])
    zero = preprocess_raw(_raw(data), BandpassSpec(8, 24, "ellip", 3, causal=False)).get_data()
    causal = preprocess_raw(_raw(data), MI_BAND).get_data()
    env_zero = np.abs(signal.hilbert(zero[0]))
    env_causal = np.abs(signal.hilbert(causal[0]))
    assert abs(t[np.argmax(env_zero)] - 5.0) < 0.02
    assert t[np.argmax(env_causal)] > 5.0


def test_invalid_filter_specs_are_named():
    with pytest.raises(ValueError, match="ftype"):
        BandpassSpec(8, 24, "bessel-ish")
    with pytest.raises(ValueError, match="l_freq < h_freq"):
        BandpassSpec(24, 8)
    with pytest.raises(ValueError, match="Nyquist"):
        BandpassSpec(8, 120).sos(200.0)
    with pytest.raises(ValueError, match="causal"):
        StreamingFilter(BandpassSpec(8, 24, causal=False), 200.0, 2)
    with pytest.raises(ValueError, match=r"\(3, n_samples\)"):
        StreamingFilter(MI_BAND, 200.0, 3)(np.zeros((2, 10)))
