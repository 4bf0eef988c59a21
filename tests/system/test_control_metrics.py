"""Section 2.7 metrics on hand-made traces and decoder-model behaviour."""

import numpy as np
import pytest

from system.control.decoders import DecoderModel, load_measured, p300_default
from system.control.metrics import (
    mean_ci,
    peak_overshoot_pct,
    proportion_ci,
    settling_time_s,
    trace_metrics,
)


def test_metrics_on_hand_made_trace():
    t = np.arange(0, 10.0, 1.0)
    # start 0, target 1: rises to 1.1 (10% overshoot), leaves the 2% band last at t=5,
    # ends at 1.01 (1% error)
    pos = np.array([0.0, 0.5, 1.1, 0.95, 1.03, 1.05, 1.01, 1.015, 1.01, 1.01])
    m = trace_metrics(t, pos, 0.0, 1.0)
    assert m.overshoot_pct == pytest.approx(10.0)  # eq. 2.35
    assert m.sse_pct == pytest.approx(1.0)
    assert m.settling_time_s == pytest.approx(6.0)
    assert m.success


def test_negative_direction_and_failure():
    t = np.linspace(0, 1, 5)
    pos = np.array([0.0, -0.3, -0.52, -0.55, -0.45])  # target -0.5
    m = trace_metrics(t, pos, 0.0, -0.5)
    assert m.overshoot_pct == pytest.approx(10.0)
    assert m.sse_pct == pytest.approx(10.0)
    assert not m.success
    assert m.settling_time_s == float("inf")


def test_no_overshoot_and_validation():
    assert peak_overshoot_pct(np.array([0.0, 0.5, 0.9]), 0.0, 1.0) == 0.0
    assert settling_time_s(np.array([0.0, 1.0]), np.array([1.0, 1.0]), 0.0, 1.0) == 0.0
    with pytest.raises(ValueError, match="target"):
        peak_overshoot_pct(np.array([0.0]), 1.0, 1.0)
    with pytest.raises(ValueError, match="t_s and position"):
        trace_metrics(np.zeros(3), np.zeros(4), 0.0, 1.0)


def test_confidence_intervals():
    mean, half = mean_ci(np.array([1.0, 2.0, 3.0, np.inf]))
    assert mean == pytest.approx(2.0) and half == pytest.approx(1.96 / np.sqrt(3))
    p, half = proportion_ci(np.array([True] * 90 + [False] * 10))
    assert p == pytest.approx(0.9) and 0.04 < half < 0.07


def test_decoder_rates_are_honoured():
    rng = np.random.default_rng(0)
    d = DecoderModel("x", tpr=0.8, fpr=0.1, window_s=1.0)
    hits = np.mean([d.detects(rng) for _ in range(20_000)])
    assert hits == pytest.approx(0.8, abs=0.01)
    # P(at least one false alarm in a 1 s window) = fpr
    windows = [any(d.false_alarm(rng, 0.01) for _ in range(100)) for _ in range(4000)]
    assert np.mean(windows) == pytest.approx(0.1, abs=0.015)
    assert p300_default().latency_mean_s == pytest.approx(0.3673, abs=1e-3)  # Table 2.6
    with pytest.raises(ValueError, match="tpr"):
        DecoderModel("bad", tpr=1.5, fpr=0.0)


def test_load_measured_metrics_csv(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text(
        "subject,run,ca,tpr,fpr,kappa,ct_s\n1,0,0.9,0.8,0.1,0.7,0.2\n2,0,0.9,0.6,0.3,0.7,0.4\n"
    )
    d = load_measured(path, p300_default())
    assert (d.tpr, d.fpr, d.compute_s) == pytest.approx((0.7, 0.2, 0.3))
    assert d.latency_mean_s == p300_default().latency_mean_s
    bad = tmp_path / "bad.csv"
    bad.write_text("subject,ca\n1,0.9\n")
    with pytest.raises(ValueError, match="lacks columns"):
        load_measured(bad, p300_default())
    with pytest.raises(FileNotFoundError):
        load_measured(tmp_path / "missing.csv", p300_default())
