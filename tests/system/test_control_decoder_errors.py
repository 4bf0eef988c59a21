"""Wrong SSVEP link selections (Table 2.2) and wrong MI directions (Table 2.3) in the loop."""

import numpy as np
import pytest

from system.control.decoders import DecoderModel, load_measured, mi_default, ssvep_default
from system.control.simulation import (
    MI_CLASSES,
    Decoders,
    LinkDynamics,
    SchemeParams,
    TaskConfig,
    make_controller,
    run_monte_carlo,
    select_link,
    simulate_link,
)


def _decoder(tpr: float, fpr: float, latency_s: float = 0.0) -> DecoderModel:
    return DecoderModel("hand-made", tpr=tpr, fpr=fpr, latency_mean_s=latency_s)


PERFECT = Decoders(
    ssvep=_decoder(1, 0), mi=_decoder(1, 0), p300=_decoder(1, 0, 0.36), errp=_decoder(1, 0, 0.3)
)
def test_wrong_class_probability_from_table_2_5():
    # per window: attended class tpr, each other class min((K - 1) fpr, 1 - tpr) / (K - 1),
    # "no decision" the rest
    np.testing.assert_allclose(ssvep_default().class_probabilities(3)[0], [0.92, 0.04, 0.04, 0])
    np.testing.assert_allclose(mi_default().class_probabilities(MI_CLASSES)[1], [0.04, 0.93, 0.03])
    capped = _decoder(0.0, 0.5).class_probabilities(3)  # wrong classes capped at 1 - tpr
    np.testing.assert_allclose(capped[2], [0.5, 0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match="n_classes"):
        mi_default().class_probabilities(1)
def test_wrong_class_probability_from_measured_metrics(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text("subject,tpr,fpr\n1,0.7,0.1\n2,0.9,0.1\n")
    d = load_measured(path, mi_default())
    np.testing.assert_allclose(d.class_probabilities(2)[0], [0.8, 0.1, 0.1])
    np.testing.assert_allclose(d.class_probabilities(3)[0], [0.8, 0.1, 0.1, 0.0])
def test_decide_frequencies_and_timing():
    rng = np.random.default_rng(0)
    mi = mi_default()
    draws = [mi.decide(rng, MI_CLASSES, attended=1) for _ in range(20000)]
    delays = np.array([d for d, _ in draws])
    correct = np.array([c == 1 for _, c in draws])
    p_decide = 0.93 + 0.04  # correct or wrong direction; 3% of windows give no decision
    assert correct.mean() == pytest.approx(0.93 / p_decide, abs=0.005)
    assert delays.mean() == pytest.approx((1.0 + 0.422) / p_decide, rel=0.02)
    assert _decoder(1, 0).decide(rng, 3, attended=2) == (1.0, 2)
    assert _decoder(0, 0).decide(rng, 3) == (float("inf"), -1)
def test_select_link_perfect_and_always_wrong():
    cfg = TaskConfig(max_time_s=20.0)
    rng = np.random.default_rng(1)
    assert select_link(_decoder(1, 0), cfg, rng, attended=1) == (1.0, 0)
    elapsed, wrong = select_link(_decoder(0, 0.5), cfg, rng)  # every decision a wrong link
    assert elapsed > cfg.max_time_s and wrong >= 10  # each costs >= 1 s window + reaction
def test_perfect_ssvep_never_picks_a_wrong_link_and_always_wrong_never_moves():
    cfg = TaskConfig(max_time_s=20.0)
    s, trials = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 5, 0, PERFECT, cfg)
    assert s.wrong_link_pct == 0 and all(ep.wrong_selections == 0 for tr in trials for ep in tr)
    wrong_ssvep = Decoders(ssvep=_decoder(0, 0.5), mi=PERFECT.mi, p300=PERFECT.p300)
    s, trials = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 3, 0, wrong_ssvep, cfg)
    assert s.wrong_link_pct == 100 and s.sr_pct == 0
    assert all(np.all(ep.position_rad == 0) for tr in trials for ep in tr)
def test_wrong_mi_direction_moves_away_then_p300_reverses_it():
    cfg = TaskConfig(hold_s=1.0)
    rng = np.random.default_rng(2)
    target = 0.8
    for n in (1, 3):
        ctrl = make_controller(
            "proposed", target, SchemeParams(n, 2.0, 0.5), PERFECT, cfg, rng, direction_ok=False
        )
        ep = simulate_link(ctrl, target, cfg, 0.0, LinkDynamics(cfg.dt_s))
        assert ep.wrong_directions == 1 and ep.position_rad.min() < -0.1  # moved away first
        assert len(ep.events_s) == n  # Algorithm 1 counts the P300 at the wrong start
        if n == 1:  # the only reversal was spent on the wrong start: link left short
            assert ep.position_rad[-1] < 0 and not ep.metrics().success
        else:  # the reversal brought it back across the target
            assert ep.position_rad.max() > target
def test_wrong_mi_direction_is_corrected_by_a_new_mi_decision():
    cfg = TaskConfig()
    rng = np.random.default_rng(3)
    target = -0.6
    ctrl = make_controller(
        "mi_errp", target, SchemeParams(interval_s=6.0), PERFECT, cfg, rng, direction_ok=False
    )
    ep = simulate_link(ctrl, target, cfg, 0.0, LinkDynamics(cfg.dt_s))
    assert ep.position_rad.max() > 0.02  # went the wrong way first
    assert len(ep.events_s) == 2  # ErrP at the wrong start, then at the target crossing
    assert ep.metrics().sse_pct < 0.5  # the offset turn then works as without the error
def test_success_falls_and_time_rises_with_decoder_error_rates():
    params, seed = SchemeParams(3, 2.0, 1.5), 11
    srs, wrong_dir = [], []
    for w in (0.0, 0.3, 0.6, 0.9):  # MI: P(correct) = 1 - w, P(wrong direction) = w
        dec = Decoders(mi=DecoderModel("mi", tpr=1 - w, fpr=w, compute_s=0.422))
        s, _ = run_monte_carlo("proposed", params, 25, seed, dec)
        srs.append(s.sr_pct)
        wrong_dir.append(s.wrong_dir_pct)
    assert np.all(np.diff(srs) < 0) and np.all(np.diff(wrong_dir) > 0)
    assert wrong_dir[0] == 0 and srs[-1] < 0.3 * srs[0]
    ts, wrong_link = [], []
    for w in (0.0, 0.3, 0.6):  # SSVEP: P(wrong link) = min(2 w, 1 - tpr)
        dec = Decoders(ssvep=DecoderModel("ssvep", tpr=1 - w, fpr=w / 2, compute_s=0.091))
        s, _ = run_monte_carlo("proposed", params, 25, seed, dec)
        ts.append(s.ts_s)
        wrong_link.append(s.wrong_link_pct)
    assert np.all(np.diff(ts) > 0) and np.all(np.diff(wrong_link) > 0)
