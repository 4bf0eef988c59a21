"""ICA unmixing of known sources; the ERD/ERS ground-truth criterion (eq. 2.1)."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.features import ICAProjection, erd_ers_consistent, erd_ers_ground_truth, erd_ers_trace

FS = 200.0


def test_ica_recovers_independent_sources():
    rng = np.random.default_rng(0)
    n, t = 20, 500
    time = np.arange(n * t) / FS
    sources = np.stack([np.sign(np.sin(2 * np.pi * 3 * time)),       # square wave
                        rng.laplace(size=n * t),                       # super-Gaussian
                        rng.uniform(-1, 1, size=n * t)])               # sub-Gaussian
    mixing = np.array([[1.0, 0.5, 0.3], [0.4, 1.0, -0.6], [-0.2, 0.7, 1.0]])
    X = (mixing @ sources * 1e-5).reshape(3, n, t).transpose(1, 0, 2)  # volts
    ica = ICAProjection().fit(X)
    S = ica.transform(X).transpose(1, 0, 2).reshape(3, -1)
    corr = np.abs(np.corrcoef(S, sources)[:3, 3:])
    assert (corr.max(axis=1) > 0.98).all()
    assert sorted(corr.argmax(axis=1)) == [0, 1, 2]                     # one source each
    np.testing.assert_allclose(S.std(axis=1), 1.0, rtol=1e-6)
    with pytest.raises(ValueError, match="n_components must be in 1..3"):
        ICAProjection(n_components=4).fit(X)


def test_erd_criterion_rejects_traces_off_the_ground_truth():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 50)
    v_shape = 1.0 - 0.6 * np.exp(-((t - 0.5) / 0.15) ** 2)     # ERD "v" trace
    traces = v_shape + 0.05 * rng.standard_normal((200, 50)).clip(-2.5, 2.5)
    traces[7] = 1.0                                            # no ERD at all
    traces[42, 20:30] += 0.5                                   # a burst in the dip
    keep = erd_ers_consistent(traces)
    assert not keep[7] and not keep[42]
    assert keep.sum() == 198
    assert erd_ers_consistent(traces, n_sigma=100.0).all()


def test_erd_ground_truth_per_class_and_percent_erd():
    rng = np.random.default_rng(1)
    traces = rng.standard_normal((40, 2, 30)).clip(-2, 2)
    y = np.repeat([0, 1], 20)
    traces[25] += 20.0
    keep = erd_ers_ground_truth(traces, y)
    assert keep.sum() == 39 and not keep[25]
    # amplitude halves after 1 s: power drops to a quarter -> %ERD = -75
    tt = np.arange(400) / FS
    x = np.sin(2 * np.pi * 10 * tt) * np.where(tt < 1.0, 1.0, 0.5)
    erd = erd_ers_trace(x[None, None], FS, smoothing_s=0.2, reference_s=(0.0, 0.9))
    assert erd[0, 0, 300] == pytest.approx(-75.0, abs=2.0)
    with pytest.raises(ValueError, match="reference_s"):
        erd_ers_trace(x[None, None], FS, reference_s=(1.5, 3.0))
