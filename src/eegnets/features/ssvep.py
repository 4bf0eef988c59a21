"""SSVEP features and detectors: AR (Yule-Walker) and Welch power spectra on a fine grid
around the stimulus frequencies and their harmonics (2.4.2.2, eqs. 2.21-2.23), canonical
correlation with sine/cosine references (eqs. 1.9-1.12) and the single-peak Welch detector
of 3.3.3.

Harmonics: ``n_harmonics=H`` means the frequencies f, 2f, ..., Hf; the thesis' "stimulus
frequency with its two harmonics" is H = 3.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import solve_toeplitz
from scipy.signal import welch
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.cross_decomposition import CCA

from eegnets.features._checks import check_choice, check_epochs, check_positive

SSVEP_STIMULI_HZ: tuple[float, ...] = (7.0, 10.0, 12.0)
SPECTRUM_METHODS: tuple[str, ...] = ("ar", "welch")


def harmonic_grid_hz(stimulus_hz: Sequence[float], n_harmonics: int, half_width_hz: float,
                     step_hz: float) -> np.ndarray:
    """Frequencies h f + offset for each stimulus f, harmonic h = 1..H and offset in
    [-half_width, half_width] by ``step_hz`` -> (S H K,), stimulus-major (2.4.2.2)."""
    n_side = int(round(half_width_hz / step_hz))
    offsets = np.arange(-n_side, n_side + 1) * step_hz
    return np.array([h * f + o for f in stimulus_hz for h in range(1, n_harmonics + 1)
                     for o in offsets])


def yule_walker_psd(signals: np.ndarray, freqs_hz: np.ndarray, sfreq_hz: float,
                    order: int) -> np.ndarray:
    """AR power spectral density (eq. 2.23) of each row of ``signals`` (B, T) at ``freqs_hz``
    -> (B, F); AR parameters from the Yule-Walker equations (biased autocorrelation)."""
    y = signals - signals.mean(axis=-1, keepdims=True)
    n_times = y.shape[-1]
    spec = np.fft.rfft(y, n=2 * n_times, axis=-1)
    acf = np.fft.irfft(np.abs(spec) ** 2, axis=-1)[:, :order + 1] / n_times
    z = np.exp(-2j * np.pi * np.outer(np.arange(1, order + 1), freqs_hz) / sfreq_hz)
    psd = np.empty((len(y), len(freqs_hz)))
    for i, r in enumerate(acf):
        phi = solve_toeplitz(r[:order], r[1:])       # predictor; eq. 2.21: a = -phi
        noise_var = r[0] - phi @ r[1:]
        psd[i] = noise_var / np.abs(1.0 - phi @ z) ** 2 / sfreq_hz   # eq. 2.23
    return psd


class SpectralPowerFeatures(TransformerMixin, BaseEstimator):
    """Log power at the grid of :func:`harmonic_grid_hz` per channel (2.4.2.2):
    (n, C, T) -> (n, C S H K); with the defaults and two channels (O1, O2) that is
    2 x 3 stimuli x 3 (fundamental + 2 harmonics) x 11 = 198 features.

    ``method='ar'``: Yule-Walker AR spectrum of order ``ar_order`` (eqs. 2.21-2.23; the
    thesis gives no order, 20 is our default), evaluated at the grid exactly.
    ``method='welch'``: ``scipy.signal.welch`` with Hann windows of ``welch_window_s``,
    zero-padded to a ``step_hz`` resolution and linearly interpolated
    onto the grid. Fitted: ``freqs_hz_`` (S H K,).

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    method : {"ar", "welch"}
        Spectrum estimate.
    stimulus_hz : sequence of float
        Stimulus frequencies in Hz.
    n_harmonics : int
        Harmonics per stimulus (the fundamental included).
    half_width_hz, step_hz : float
        Half width and step of the grid around each harmonic, in Hz.
    ar_order : int
        AR model order of ``method="ar"``.
    welch_window_s : float
        Welch window length in seconds.
    """

    def __init__(self, sfreq_hz: float, method: str = "ar",
                 stimulus_hz: Sequence[float] = SSVEP_STIMULI_HZ, n_harmonics: int = 3,
                 half_width_hz: float = 0.5, step_hz: float = 0.1, ar_order: int = 20,
                 welch_window_s: float = 1.0) -> None:
        self.sfreq_hz = sfreq_hz
        self.method = method
        self.stimulus_hz = stimulus_hz
        self.n_harmonics = n_harmonics
        self.half_width_hz = half_width_hz
        self.step_hz = step_hz
        self.ar_order = ar_order
        self.welch_window_s = welch_window_s

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> SpectralPowerFeatures:
        X = check_epochs(X, "SpectralPowerFeatures")
        check_choice("method", self.method, SPECTRUM_METHODS)
        check_positive("n_harmonics", self.n_harmonics, integer=True)
        check_positive("step_hz", self.step_hz)
        self.freqs_hz_ = harmonic_grid_hz(self.stimulus_hz, self.n_harmonics,
                                          self.half_width_hz, self.step_hz)
        if self.freqs_hz_.max() >= self.sfreq_hz / 2 or self.freqs_hz_.min() <= 0:
            raise ValueError(f"the grid spans {self.freqs_hz_.min():.2f}-"
                             f"{self.freqs_hz_.max():.2f} Hz; it must lie in (0, "
                             f"{self.sfreq_hz / 2}) Hz (Nyquist)")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = check_epochs(X, "SpectralPowerFeatures")
        n, c, t = X.shape
        rows = X.reshape(n * c, t)
        if self.method == "ar":
            psd = yule_walker_psd(rows, self.freqs_hz_, self.sfreq_hz, self.ar_order)
        else:
            nperseg = min(t, int(round(self.welch_window_s * self.sfreq_hz)))
            nfft = max(nperseg, int(round(self.sfreq_hz / self.step_hz)))
            f, pxx = welch(rows, fs=self.sfreq_hz, nperseg=nperseg, nfft=nfft, axis=-1)
            psd = np.stack([np.interp(self.freqs_hz_, f, p) for p in pxx])
        return np.log(np.maximum(psd, np.finfo(float).tiny)).reshape(n, -1)


def sine_cosine_references(freq_hz: float, n_harmonics: int, n_times: int,
                           sfreq_hz: float) -> np.ndarray:
    """Reference matrix Y of 1.6.1.2: sin/cos of 2 pi h f t, h = 1..H -> (2H, T)."""
    t = np.arange(1, n_times + 1) / sfreq_hz
    phase = 2 * np.pi * freq_hz * np.outer(np.arange(1, n_harmonics + 1), t)
    return np.stack([np.sin(phase), np.cos(phase)], axis=1).reshape(2 * n_harmonics, n_times)


class CCAFeatures(TransformerMixin, BaseEstimator):
    """Largest canonical correlation (eqs. 1.9-1.12) between each epoch's channels and the
    sine/cosine references of each stimulus: (n, C, T) -> (n, S). scikit-learn's ``CCA``
    with one component; ``rho`` is the correlation of the two canonical variates.

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    stimulus_hz : sequence of float
        Stimulus frequencies in Hz.
    n_harmonics : int
        Harmonics of each stimulus in its references.
    """

    def __init__(self, sfreq_hz: float, stimulus_hz: Sequence[float] = SSVEP_STIMULI_HZ,
                 n_harmonics: int = 3) -> None:
        self.sfreq_hz = sfreq_hz
        self.stimulus_hz = stimulus_hz
        self.n_harmonics = n_harmonics

    def fit(self, X: np.ndarray, y: np.ndarray | None = None) -> CCAFeatures:
        check_epochs(X, "CCAFeatures")
        check_positive("n_harmonics", self.n_harmonics, integer=True)
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        X = check_epochs(X, "CCAFeatures")
        refs = [sine_cosine_references(f, self.n_harmonics, X.shape[-1], self.sfreq_hz).T
                for f in self.stimulus_hz]
        rho = np.empty((len(X), len(refs)))
        for i, epoch in enumerate(X):
            for j, ref in enumerate(refs):
                u, v = CCA(n_components=1).fit(epoch.T, ref).transform(epoch.T, ref)
                rho[i, j] = np.corrcoef(u[:, 0], v[:, 0])[0, 1]    # eq. 1.11
        return rho


class _StimulusScoreClassifier(ClassifierMixin, BaseEstimator):
    """Training-free SSVEP classifier: class i is stimulus ``stimulus_hz[i]`` (labels in
    sorted order); predicts the stimulus of highest score."""

    stimulus_hz: Sequence[float]

    def fit(self, X: np.ndarray, y: np.ndarray) -> _StimulusScoreClassifier:
        check_epochs(X, type(self).__name__)
        self.classes_ = np.unique(y)
        if len(self.classes_) != len(self.stimulus_hz):
            raise ValueError(f"{type(self).__name__} maps labels to stimulus_hz="
                             f"{list(self.stimulus_hz)} in order; got {len(self.classes_)} "
                             f"classes {self.classes_.tolist()}")
        return self

    def _scores(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self._scores(X), axis=1)]


class CCAClassifier(_StimulusScoreClassifier):
    """SSVEP by CCA (1.6.1.2): the stimulus whose references correlate best.

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    stimulus_hz : sequence of float
        Stimulus frequencies in Hz; the sorted training labels stand for them in order.
    n_harmonics : int
        Harmonics of each stimulus in its references.
    """

    def __init__(self, sfreq_hz: float, stimulus_hz: Sequence[float] = SSVEP_STIMULI_HZ,
                 n_harmonics: int = 3) -> None:
        self.sfreq_hz = sfreq_hz
        self.stimulus_hz = stimulus_hz
        self.n_harmonics = n_harmonics

    def _scores(self, X: np.ndarray) -> np.ndarray:
        return CCAFeatures(self.sfreq_hz, self.stimulus_hz, self.n_harmonics).transform(X)


PEAK_SCALES = ("absolute", "snr", "baseline")  # SinglePeakDetector(peak=...)


class SinglePeakDetector(_StimulusScoreClassifier):
    """Thresholded single-peak Welch detector (3.3.3).

    Score of stimulus f: the channel-averaged Welch PSD's peak within ``f h +- search_hz``
    (thesis: 1 Hz), summed over harmonics h = 1..H. The stimulus of highest score is
    reported only if its score is at least ``min_peak_ratio`` times the runner-up's (a
    single dominant peak); otherwise the trial gets ``no_peak_label`` (no SSVEP).

    ``peak="absolute"`` is the thesis' raw PSD peak. EEG power falls roughly as 1/f and the
    alpha rhythm sits near 10 Hz, so raw peaks favour the lowest stimulus whatever was
    gazed at; ``peak="snr"`` (ours) divides each peak by the mean PSD of the ``flank_hz``
    wide bands just outside its search window, the usual SSVEP signal-to-noise ratio;
    ``peak="baseline"`` (ours) divides the PSD by the mean PSD of the training trials, all
    classes together, so that a stimulus counts by how much it raises its own bins above
    what they usually hold (a 10 Hz stimulus under a strong alpha rhythm, for instance).

    Parameters
    ----------
    sfreq_hz : float
        Sampling rate in Hz.
    stimulus_hz : sequence of float
        Stimulus frequencies in Hz; the sorted training labels stand for them in order.
    n_harmonics : int
        Harmonics H summed in each score.
    search_hz : float
        Half width of the peak search window around each harmonic, in Hz.
    min_peak_ratio : float
        Best score over the runner-up's needed to report a stimulus.
    welch_window_s : float
        Welch window length in seconds.
    no_peak_label : int
        Label of a trial without a dominant peak.
    peak : {"absolute", "snr", "baseline"}
        How a peak is measured (see above).
    flank_hz : float
        Width of the flanking bands of ``peak="snr"``, in Hz.
    """

    def __init__(self, sfreq_hz: float, stimulus_hz: Sequence[float] = SSVEP_STIMULI_HZ,
                 n_harmonics: int = 3, search_hz: float = 1.0, min_peak_ratio: float = 1.5,
                 welch_window_s: float = 1.0, no_peak_label: int = -1,
                 peak: str = "absolute", flank_hz: float = 1.0) -> None:
        self.sfreq_hz = sfreq_hz
        self.stimulus_hz = stimulus_hz
        self.n_harmonics = n_harmonics
        self.search_hz = search_hz
        self.min_peak_ratio = min_peak_ratio
        self.welch_window_s = welch_window_s
        self.no_peak_label = no_peak_label
        self.peak = peak
        self.flank_hz = flank_hz

    def fit(self, X: np.ndarray, y: np.ndarray) -> SinglePeakDetector:
        super().fit(X, y)
        if self.peak not in PEAK_SCALES:
            raise ValueError(f"SinglePeakDetector: peak must be one of {PEAK_SCALES}, got "
                             f"{self.peak!r}")
        if self.peak == "baseline":
            self.baseline_psd_ = self._psd(X)[1].mean(axis=0)
        return self

    def _psd(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies (F,) and channel-averaged Welch PSD (n, F)."""
        X = check_epochs(X, "SinglePeakDetector")
        nperseg = min(X.shape[-1], int(round(self.welch_window_s * self.sfreq_hz)))
        f, pxx = welch(X, fs=self.sfreq_hz, nperseg=nperseg, axis=-1)
        return f, pxx.mean(axis=1)

    def _scores(self, X: np.ndarray) -> np.ndarray:
        f, pxx = self._psd(X)
        if self.peak == "baseline":
            pxx = pxx / np.maximum(self.baseline_psd_, np.finfo(float).tiny)
        scores = np.zeros((len(X), len(self.stimulus_hz)))
        for j, stim in enumerate(self.stimulus_hz):
            for h in range(1, self.n_harmonics + 1):
                offset = np.abs(f - h * stim)
                near = offset <= self.search_hz
                if not near.any():
                    continue
                peak = pxx[:, near].max(axis=1)
                if self.peak == "snr":
                    flank = (offset > self.search_hz) & (offset <= self.search_hz + self.flank_hz)
                    if not flank.any():
                        raise ValueError(f"SinglePeakDetector: no PSD bin within flank_hz="
                                         f"{self.flank_hz} of the {h * stim:g} Hz window; "
                                         "widen flank_hz or welch_window_s")
                    peak = peak / np.maximum(pxx[:, flank].mean(axis=1), np.finfo(float).tiny)
                scores[:, j] += peak
        return scores

    def predict(self, X: np.ndarray) -> np.ndarray:
        scores = self._scores(X)
        top2 = np.sort(scores, axis=1)[:, -2:]
        single = top2[:, 1] >= self.min_peak_ratio * top2[:, 0]
        return np.where(single, self.classes_[np.argmax(scores, axis=1)], self.no_peak_label)
