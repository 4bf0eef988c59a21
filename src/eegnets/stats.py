"""Statistical validation of thesis 2.6 and 4.7.2: one-sample t-tests of trial features
against a population mean (eq. 2.32; Tables 2.6-2.9), the features they test (P300 latency,
SSVEP peak amplitude), percentage ERD/ERS, and the Friedman rank test of classifiers
(eqs. 2.33-2.34 = eq. 4.17; Tables 2.10-2.13, 4.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal, stats


@dataclass(frozen=True)
class TTestResult:
    """Row of Tables 2.7 / 2.8: sample mean, population mean, sample SD (ddof=1), t, p."""

    sample_mean: float
    population_mean: float
    sd_sample: float
    t_stat: float
    p_value: float
    significant: bool


def one_sample_ttest(samples: np.ndarray, population_mean: float,
                     alpha: float = 0.05) -> TTestResult:
    """Two-sided one-sample t-test of H0: mu = population mean (eq. 2.32), df = n - 1."""
    x = np.asarray(samples, dtype=float)
    if x.ndim != 1 or len(x) < 2:
        raise ValueError(f"need a 1-D sample of at least 2 values, got shape {x.shape}")
    res = stats.ttest_1samp(x, population_mean)
    return TTestResult(float(x.mean()), float(population_mean), float(x.std(ddof=1)),
                       float(res.statistic), float(res.pvalue), bool(res.pvalue < alpha))


def peak_latency_s(erp: np.ndarray, times_s: np.ndarray, window_s: tuple[float, float] = (
        0.25, 0.5)) -> np.ndarray:
    """Latency of the highest peak inside ``window_s`` (2.6: "the time instant when the
    highest peak of the P300 occurs"); ``erp`` is (..., T) on ``times_s`` (T,)."""
    mask = (times_s >= window_s[0]) & (times_s <= window_s[1])
    if not mask.any():
        raise ValueError(f"window {window_s} s lies outside the epoch "
                         f"[{times_s[0]:.3f}, {times_s[-1]:.3f}] s")
    return times_s[mask][np.argmax(erp[..., mask], axis=-1)]


def psd_db(x: np.ndarray, sfreq: float, nperseg: int | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Welch power spectral density of (..., T) in dB (10 log10 of V^2/Hz x 1e12, i.e. of
    µV^2/Hz); returns (freqs_hz, psd_db)."""
    freqs, psd = signal.welch(x, fs=sfreq, nperseg=nperseg or min(x.shape[-1], int(2 * sfreq)),
                              axis=-1)
    return freqs, 10.0 * np.log10(psd * 1e12 + 1e-30)


def peak_amplitude_db(x: np.ndarray, sfreq: float, band_hz: tuple[float, float]
                      ) -> np.ndarray:
    """Highest PSD value (dB) in ``band_hz`` (2.6: the SSVEP peak in 6.5-7.5 Hz)."""
    freqs, p = psd_db(x, sfreq)
    mask = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    if not mask.any():
        raise ValueError(f"band {band_hz} Hz holds no frequency bin (resolution "
                         f"{freqs[1] - freqs[0]:.2f} Hz)")
    return p[..., mask].max(axis=-1)


def percent_erd(power: np.ndarray, times_s: np.ndarray,
                reference_s: tuple[float, float]) -> np.ndarray:
    """Band power relative to a reference interval, ERD% = (A - R) / R x 100 (negative:
    desynchronisation, positive: synchronisation; Fig. 2.23). ``power`` is (..., T)."""
    mask = (times_s >= reference_s[0]) & (times_s < reference_s[1])
    if not mask.any():
        raise ValueError(f"reference interval {reference_s} s lies outside the epoch")
    ref = power[..., mask].mean(axis=-1, keepdims=True)
    return 100.0 * (power - ref) / ref


@dataclass(frozen=True)
class FriedmanResult:
    """Ranks (N, k) with 1 = best, rank sums R_j (eq. 2.33), the statistic (eq. 2.34 /
    4.17), the critical chi-square value, its degrees of freedom, and the decision."""

    ranks: np.ndarray
    rank_sums: np.ndarray
    chi2_f: float
    critical: float
    dof: int
    rejected: bool


def friedman_test(scores: np.ndarray, alpha: float = 0.05) -> FriedmanResult:
    """Friedman test over ``scores`` (N datasets x k classifiers; higher is better).

    The statistic is eq. 2.34 (= eq. 4.17) with average ranks for ties; under H0 it follows
    chi-square with k - 1 degrees of freedom (2.6), which is what we compare against. (The
    critical values printed in Table 4.3, 16.91 for 9 and 15.50 for 8 classifiers, are the
    95 % quantiles for k, not k - 1, degrees of freedom; Table 2.10's 9.48 for 5 classifiers
    uses k - 1 = 4.)
    """
    s = np.asarray(scores, dtype=float)
    if s.ndim != 2 or s.shape[0] < 2 or s.shape[1] < 2:
        raise ValueError(f"scores must be (datasets >= 2, classifiers >= 2), got {s.shape}")
    n, k = s.shape
    ranks = np.apply_along_axis(stats.rankdata, 1, -s)
    rank_sums = ranks.sum(axis=0)
    chi2_f = 12.0 / (n * k * (k + 1)) * float((rank_sums**2).sum()) - 3.0 * n * (k + 1)
    critical = float(stats.chi2.ppf(1.0 - alpha, k - 1))
    return FriedmanResult(ranks, rank_sums, chi2_f, critical, k - 1, chi2_f > critical)
