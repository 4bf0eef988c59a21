"""The synthetic generator produces the signatures it claims."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from eegnets.epochs import load_subject_epochs
from eegnets.montage import THESIS_CHANNELS
from eegnets.reference import csp_lda
from eegnets.synthetic import SyntheticErrP, SyntheticMotorImagery, SyntheticP300, SyntheticSSVEP


def _segments(raw, description: str, start_s: float, stop_s: float,
              lowpass_hz: float | None = None) -> np.ndarray:
    """(n_events, C, T) raw data (µV) from ``start_s`` to ``stop_s`` after each event,
    optionally low-passed (zero phase) first."""
    sf = raw.info["sfreq"]
    data = raw.get_data() * 1e6
    if lowpass_hz:
        data = signal.sosfiltfilt(signal.butter(4, lowpass_hz, fs=sf, output="sos"), data)
    onsets = [a["onset"] for a in raw.annotations if a["description"] == description]
    a, b = int(start_s * sf), int(stop_s * sf)
    return np.stack([data[:, int(o * sf) + a:int(o * sf) + b] for o in onsets])


def _band_power(x: np.ndarray, sf: float, band: tuple[float, float]) -> np.ndarray:
    sos = signal.butter(4, band, btype="bandpass", fs=sf, output="sos")
    return (signal.sosfiltfilt(sos, x, axis=-1) ** 2).mean(axis=-1)


@pytest.fixture(scope="module")
def mi_sessions(mi_with_rest):
    return mi_with_rest.load(1)


def _mean_power(sessions, description, band, start_s=1.0, stop_s=4.0):
    return np.concatenate([_band_power(_segments(r, description, start_s, stop_s), 200.0, band)
                           for r in sessions]).mean(axis=0)


@pytest.mark.parametrize("band", [(8.0, 12.0), (16.0, 24.0)])
def test_erd_is_contralateral(mi_sessions, band):
    """Mu and beta power drop over C3 for right-hand, C4 for left-hand, Cz for feet imagery."""
    ch = {c: THESIS_CHANNELS.index(c) for c in ("C3", "C4", "Cz")}
    rest = _mean_power(mi_sessions, "rest", band)
    right = _mean_power(mi_sessions, "right", band)
    left = _mean_power(mi_sessions, "left", band)
    feet = _mean_power(mi_sessions, "feet", band)
    assert right[ch["C3"]] < 0.8 * rest[ch["C3"]]
    assert left[ch["C4"]] < 0.8 * rest[ch["C4"]]
    assert feet[ch["Cz"]] < 0.8 * rest[ch["Cz"]]
    # contralateral, not everywhere: right-hand imagery leaves C4 nearer to rest than C3
    assert right[ch["C3"]] / rest[ch["C3"]] < right[ch["C4"]] / rest[ch["C4"]]
    assert left[ch["C4"]] / rest[ch["C4"]] < left[ch["C3"]] / rest[ch["C3"]]


def test_beta_rebound_after_imagery(mi_sessions):
    """Beta power over C3 just after right-hand imagery ends exceeds that during imagery."""
    c3 = THESIS_CHANNELS.index("C3")
    during = _mean_power(mi_sessions, "right", (16.0, 24.0), 1.5, 3.5)[c3]
    after = _mean_power(mi_sessions, "right", (16.0, 24.0), 4.4, 5.2)[c3]
    assert after > 1.5 * during


def test_background_has_line_noise_alpha_and_frontal_blinks(mi_sessions):
    raw = mi_sessions[0]
    data = raw.get_data() * 1e6
    freqs, psd = signal.welch(data, fs=200.0, nperseg=400)
    at = {f: np.argmin(np.abs(freqs - f)) for f in (10.0, 30.0, 45.0, 50.0)}
    assert np.all(psd[:, at[50.0]] > 10 * psd[:, at[45.0]])       # 50 Hz line
    o1 = THESIS_CHANNELS.index("O1")
    assert psd[o1, at[10.0]] > 5 * psd[o1, at[30.0]]              # occipital alpha
    slow = signal.sosfiltfilt(signal.butter(2, 4.0, fs=200.0, output="sos"), data, axis=-1)
    fz = THESIS_CHANNELS.index("Fz")
    assert np.percentile(np.abs(slow[fz]), 99.9) > 2 * np.percentile(np.abs(slow[o1]), 99.9)


def test_p300_peak_in_target_grand_average(p300_source):
    """Target average at Pz peaks 250-500 ms after the flash; Pz > Cz > Fz; non-targets flat."""
    sessions = p300_source.load(1)
    target = np.concatenate([_segments(r, "target", -0.1, 0.8, 12.0) for r in sessions]).mean(0)
    nontarget = np.concatenate([_segments(r, "nontarget", -0.1, 0.8, 12.0)
                                for r in sessions]).mean(0)
    target -= target[:, :20].mean(axis=1, keepdims=True)      # 100 ms pre-flash baseline
    nontarget -= nontarget[:, :20].mean(axis=1, keepdims=True)
    pz, cz, fz = (THESIS_CHANNELS.index(c) for c in ("Pz", "Cz", "Fz"))
    t = np.arange(target.shape[1]) / 200.0 - 0.1
    peak_t = t[np.argmax(target[pz])]
    assert 0.25 <= peak_t <= 0.5
    window = (t > 0.25) & (t < 0.5)
    # the difference wave cancels what targets and non-targets share (blinks on Fz, VEPs)
    amp = (target - nontarget)[:, window].max(axis=1)
    assert amp[pz] > amp[cz] > amp[fz] > 0
    assert amp[pz] > 3 * np.abs(nontarget[pz, window] - nontarget[pz, window].mean()).max()


def test_oddball_sequences_have_one_target_per_repetition(p300_source):
    raw = p300_source.load(2)[0]
    flashes = [a for a in raw.annotations if a["description"] in ("target", "nontarget")]
    src = p300_source
    assert len(flashes) == src.trials_per_session * src.n_objects * src.n_repetitions
    per_trial: dict[int, list] = {}
    for a in flashes:
        per_trial.setdefault(a["extras"]["trial"], []).append(a)
    for trial in per_trial.values():
        targets = {a["extras"]["object"] for a in trial if a["description"] == "target"}
        assert len(targets) == 1
        n_target = sum(a["description"] == "target" for a in trial)
        assert n_target == p300_source.n_repetitions


def test_protocol_timing_and_balance():
    gen = SyntheticMotorImagery(n_subjects=1, n_sessions=1, trials_per_session=30)
    raw = gen.load(1)[0]
    assert raw.info["sfreq"] == 200.0 and tuple(raw.ch_names) == THESIS_CHANNELS
    ann = list(raw.annotations)
    fixations = [a["onset"] for a in ann if a["description"] == "fixation"]
    cues = [a for a in ann if a["description"] in ("left", "right", "feet")]
    # fixation 2 s + blank 2 s, then the cue (4.5.2)
    assert np.allclose(np.array([c["onset"] for c in cues]) - np.array(fixations), 4.0)
    counts = {c: sum(a["description"] == c for a in cues) for c in ("left", "right", "feet")}
    assert counts == {"left": 10, "right": 10, "feet": 10}


def test_deterministic_per_seed_and_varies_across_subjects():
    kw = dict(n_subjects=2, n_sessions=1, trials_per_session=3)
    a = SyntheticP300(seed=3, **kw).load(1)[0].get_data()
    b = SyntheticP300(seed=3, **kw).load(1)[0].get_data()
    c = SyntheticP300(seed=3, **kw).load(2)[0].get_data()
    d = SyntheticP300(seed=4, **kw).load(1)[0].get_data()
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[:, :1000], c[:, :1000])
    assert not np.allclose(a, d)


def test_invalid_generator_arguments():
    with pytest.raises(ValueError, match="classes"):
        SyntheticMotorImagery(classes=("left", "tongue"))
    with pytest.raises(ValueError, match="latency_s"):
        SyntheticP300(latency_s=0.9)
    with pytest.raises(ValueError, match="subject 7"):
        SyntheticP300(n_subjects=2).load(7)


def test_default_difficulty_puts_csp_lda_where_documented(mi_paradigm):
    """The default synthetic MI puts one-vs-rest CSP + LDA near published 3-class results
    (about 70-90 %), not at the ceiling, so that decoders can differ."""
    source = SyntheticMotorImagery(n_subjects=4)
    accs = []
    for subject in source.subjects:
        e = load_subject_epochs(source, subject, mi_paradigm)
        train = e.session != 5
        accs.append(csp_lda().fit(e.X[train], e.y[train]).score(e.X[~train], e.y[~train]))
    assert 0.65 <= np.mean(accs) <= 0.92
    assert max(accs) < 1.0


def test_ssvep_follows_the_stimulus_and_its_harmonic():
    gen = SyntheticSSVEP(n_subjects=1, n_sessions=1, trials_per_session=12)
    raw = gen.load(1)[0]
    o1, fz = THESIS_CHANNELS.index("O1"), THESIS_CHANNELS.index("Fz")
    power = {}
    for cls in gen.classes:
        seg = _segments(raw, cls, 0.5, 4.0)
        freqs, psd = signal.welch(seg, fs=200.0, nperseg=700, axis=-1)
        power[cls] = psd.mean(axis=0)
    at = lambda f: int(np.argmin(np.abs(freqs - f)))  # noqa: E731
    for f, cls in zip(gen.frequencies_hz, gen.classes, strict=True):
        others = [c for c in gen.classes if c != cls]
        # the 10 Hz fundamental shares its bin with the ongoing alpha rhythm in every trial
        if abs(f - gen.background.alpha_hz) > 1.5:
            assert power[cls][o1, at(f)] > 3 * max(power[c][o1, at(f)] for c in others)
        assert power[cls][o1, at(2 * f)] > 2 * max(power[c][o1, at(2 * f)] for c in others)
        assert power[cls][o1, at(2 * f)] > 3 * power[cls][fz, at(2 * f)]


def test_errp_has_ern_then_pe():
    sessions = SyntheticErrP(n_subjects=1, n_sessions=2, trials_per_session=20).load(1)
    err = np.concatenate([_segments(r, "error", -0.1, 0.6, 20.0) for r in sessions]).mean(0)
    ok = np.concatenate([_segments(r, "correct", -0.1, 0.6, 20.0) for r in sessions]).mean(0)
    diff = (err - err[:, :20].mean(1, keepdims=True)) - (ok - ok[:, :20].mean(1, keepdims=True))
    t = np.arange(diff.shape[1]) / 200.0 - 0.1
    fz, cz, pz = (THESIS_CHANNELS.index(c) for c in ("Fz", "Cz", "Pz"))
    ern = (t >= 0.03) & (t <= 0.12)
    pe = (t >= 0.2) & (t <= 0.4)
    assert diff[cz, ern].min() < -3.0 and diff[fz, ern].min() < -1.5   # frontocentral
    assert 0.04 <= t[ern][np.argmin(diff[cz, ern])] <= 0.11
    assert diff[pz, pe].max() > 2.0 and diff[cz, pe].max() > 2.0
