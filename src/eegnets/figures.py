"""Figures of the recorded brain signals in the style of thesis Figs. 2.21-2.23: single
trials (thin dotted) with their grand average (solid) for ERPs, power spectra of SSVEP
trials, and the time course of %ERD/ERS in the mu and beta bands."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from bcirun.files import atomic_write  # noqa: E402
from eegnets.stats import percent_erd, psd_db  # noqa: E402


def _save(fig: plt.Figure, path: str | Path) -> Path:
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=120, format="png"))
    plt.close(fig)
    return Path(path)


def plot_trials_and_average(trials_uv: np.ndarray, times_s: np.ndarray, title: str,
                            path: str | Path, ylabel: str = "amplitude (µV)",
                            n_shown: int = 6) -> Path:
    """Figs. 2.21 / 1.3-1.5: up to ``n_shown`` single trials dotted, grand average solid.
    ``trials_uv`` is (n_trials, T)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for trial in trials_uv[:n_shown]:
        ax.plot(times_s, trial, ":", lw=0.8, alpha=0.7)
    ax.plot(times_s, trials_uv.mean(axis=0), "k-", lw=2, label=f"mean of {len(trials_uv)}")
    ax.axvline(0.0, color="grey", lw=0.5)
    ax.set_xlabel("time after event (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_psd(trials: np.ndarray, sfreq: float, labels: Sequence[str], title: str,
             path: str | Path, fmax_hz: float = 40.0) -> Path:
    """Fig. 2.22: mean Welch PSD (dB) of each group of (n, T) trials in ``trials`` (a list)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for group, label in zip(trials, labels, strict=True):
        freqs, p = psd_db(group, sfreq)
        keep = freqs <= fmax_hz
        ax.plot(freqs[keep], p[:, keep].mean(axis=0), label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD (dB re 1 µV²/Hz)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_percent_erd(trials_v: np.ndarray, times_s: np.ndarray, sfreq: float,
                     reference_s: tuple[float, float], title: str, path: str | Path,
                     bands_hz: Sequence[tuple[float, float]] = ((8.0, 12.0), (13.0, 24.0))
                     ) -> Path:
    """Fig. 2.23: %ERD/ERS (eq. in ``stats.percent_erd``) of the band power averaged over
    trials, smoothed over 0.25 s, for each band. ``trials_v`` is (n_trials, T); the first
    and last 0.5 s, where the band-pass filter rings, are not drawn."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    smooth = np.ones(int(0.25 * sfreq)) / int(0.25 * sfreq)
    shown = (times_s >= times_s[0] + 0.5) & (times_s <= times_s[-1] - 0.5)
    for band in bands_hz:
        sos = signal.butter(4, band, btype="bandpass", fs=sfreq, output="sos")
        power = (signal.sosfiltfilt(sos, trials_v, axis=-1) ** 2).mean(axis=0)
        power = np.convolve(power, smooth, mode="same")
        ax.plot(times_s[shown], percent_erd(power, times_s, reference_s)[shown],
                label=f"{band[0]:g}-{band[1]:g} Hz")
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.axvspan(*reference_s, color="grey", alpha=0.15, label="reference")
    ax.set_xlabel("time after cue (s)")
    ax.set_ylabel("ERD/ERS (%)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)
