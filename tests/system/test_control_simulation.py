"""Closed-loop simulation: dynamics, Algorithm 1 events, schemes."""

import numpy as np
import pytest

from system.control.decoders import DecoderModel
from system.control.simulation import (
    INNER_LAG_S,
    SCHEMES,
    Decoders,
    EventDetector,
    LinkDynamics,
    ProposedController,
    SchemeParams,
    TaskConfig,
    make_controller,
    nominal_k_over_ts,
    run_monte_carlo,
    simulate_link,
)


def _perfect(latency_s: float = 0.0) -> DecoderModel:
    return DecoderModel("perfect", tpr=1.0, fpr=0.0, latency_mean_s=latency_s)
def test_link_dynamics_step_matches_inner_loop_dc_gain():
    link = LinkDynamics(0.01)
    for _ in range(300):
        link.step(1.0)
    assert link.velocity_rad_s == pytest.approx(30 / 35.02, rel=1e-3)  # G_in(0)
def test_proposed_reverses_at_each_p300_and_stops_after_n():
    cfg = TaskConfig(hold_s=1.0)
    rng = np.random.default_rng(0)
    params = SchemeParams(3, 1.0, 0.5, "continuous")
    ctrl = ProposedController(0.8, params, EventDetector(_perfect(0.3), rng), cfg.dt_s)
    ep = simulate_link(ctrl, 0.8, cfg, 0.0, LinkDynamics(cfg.dt_s))
    assert len(ep.events_s) == 3
    # the reference changes sign at the first two events and is zero after the third
    for t_ev, expect in zip(ep.events_s, (-1, 1, 0), strict=True):
        i = int(np.searchsorted(ep.t_s, t_ev)) + 1
        assert np.sign(ep.velocity_ref_rad_s[i]) == expect
    # each event comes ~0.3 s after the reference started pointing away from the target
    err = 0.8 - np.concatenate([[0.0], ep.position_rad[:-1]])  # error seen by each command
    away = ep.velocity_ref_rad_s * err < 0
    first_away = ep.t_s[np.argmax(away)]
    assert ep.events_s[0] - first_away == pytest.approx(0.3, abs=0.02)
    # eq. 2.3 read literally: one decay v0 e^(-lambda t) from motion onset, sign aside
    moving = np.abs(ep.velocity_ref_rad_s) > 0
    np.testing.assert_allclose(
        np.abs(ep.velocity_ref_rad_s[moving]), ctrl.v0 * np.exp(-0.5 * ep.t_s[moving]), rtol=1e-9
    )
def test_crossing_reversal_restarts_at_the_speed_before_the_zero_crossing():
    # Algorithm 1 step 5: omega = omega' e^(-lambda t), omega' the speed just before the
    # crossing, dated one mean decoder delay (0.3 s here) before the detection
    cfg = TaskConfig(hold_s=1.0)
    rng = np.random.default_rng(0)
    params = SchemeParams(3, 2.0, 1.5, "crossing")
    ctrl = ProposedController(0.8, params, EventDetector(_perfect(0.3), rng), cfg.dt_s)
    ep = simulate_link(ctrl, 0.8, cfg, 0.0, LinkDynamics(cfg.dt_s))
    assert len(ep.events_s) == 3
    t1 = ep.events_s[0]
    i = int(np.searchsorted(ep.t_s, t1))
    v_cross = ctrl.v0 * np.exp(-1.5 * (t1 - 0.3))
    assert ep.velocity_ref_rad_s[i] == pytest.approx(-v_cross, rel=1e-9)
    assert ep.velocity_ref_rad_s[i + 10] == pytest.approx(-v_cross * np.exp(-1.5 * 0.1), rel=1e-9)
    # with the restart the link returns across the target every time; the final stop is
    # much closer than the first overshoot
    m = ep.metrics()
    assert m.sse_pct < 0.3 * m.overshoot_pct
def test_link_stops_once_the_speed_falls_below_epsilon():
    # eq. 2.3's single decay with strong lambda cannot bring the link back after a reversal;
    # Algorithm 1's lower speed limit ends the movement instead of waiting for a P300
    cfg = TaskConfig(hold_s=1.0)
    rng = np.random.default_rng(0)
    params = SchemeParams(3, 2.0, 2.0, "continuous", min_speed_rad_s=1e-3)
    ctrl = ProposedController(0.8, params, EventDetector(_perfect(0.48), rng), cfg.dt_s)
    ep = simulate_link(ctrl, 0.8, cfg, 0.0, LinkDynamics(cfg.dt_s))
    assert len(ep.events_s) == 1 and ctrl.done
    assert ep.t_s[-1] < 10.0 < cfg.max_time_s
def test_unknown_scheme_is_rejected():
    with pytest.raises(ValueError, match="scheme must be"):
        make_controller(
            "nope", 1.0, SchemeParams(), Decoders(), TaskConfig(), np.random.default_rng(0)
        )
def test_monte_carlo_is_seeded_and_schemes_run():
    a, _ = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 3, seed=7)
    b, _ = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 3, seed=7)
    assert a.__repr__() == b.__repr__()  # (nan != nan, so compare the printed values)
    for scheme in SCHEMES:
        s, trials = run_monte_carlo(scheme, SchemeParams(3, 2.0, 0.5), 2, seed=1)
        assert s.n_links == 6 and 0 <= s.sr_pct <= 100
        assert all(np.isfinite(ep.position_rad).all() for trial in trials for ep in trial)
def test_perfect_decoders_fuzzy_scheme_ends_within_landmark_resolution():
    perfect = Decoders(ssvep=_perfect(), mi=_perfect(), p300=_perfect(0.36), errp=_perfect(0.3))
    _, trials = run_monte_carlo("fuzzy", SchemeParams(3, 3.0, 0.5), 5, seed=3, decoders=perfect)
    final_err = np.array(
        [(ep.target_rad - ep.position_rad[-1]) / ep.target_rad for tr in trials for ep in tr]
    )
    # the ErrP stop alone leaves ~9% of the displacement; landmarks every 3% of it bound what
    # the fuzzy corrections resolve: the target LED's zone is +-1.5%
    assert np.all(np.abs(final_err) < 0.016)
def test_stop_schemes_overshoot_by_speed_times_delay_unless_the_user_anticipates():
    # on-off MI: the link keeps its speed until the release is decoded, reaction + 0.2 s of
    # the MI window + CT after the crossing, and then coasts for the inner-loop lag
    cfg = TaskConfig(reaction_sd_s=0.0)
    perfect = Decoders(mi=_perfect())
    target, reach_s = 0.6, 6.0
    rng = np.random.default_rng(0)
    ctrl = make_controller("mi_only", target, SchemeParams(interval_s=reach_s), perfect, cfg, rng)
    ep = simulate_link(ctrl, target, cfg, 0.0, LinkDynamics(cfg.dt_s))
    delay_s = cfg.reaction_mean_s + 0.2 + INNER_LAG_S
    assert ep.position_rad[-1] - target == pytest.approx(target / reach_s * delay_s, rel=0.05)
    anticipating = TaskConfig(reaction_sd_s=0.0, anticipate_stop=True)
    ctrl = make_controller(
        "mi_only", target, SchemeParams(interval_s=reach_s), perfect, anticipating, rng
    )
    ep = simulate_link(ctrl, target, anticipating, 0.0, LinkDynamics(cfg.dt_s))
    assert ep.metrics().sse_pct < 0.5 and ep.metrics().success
def test_tolerance_band_reference():
    cfg = TaskConfig(tolerance_span_rad=np.pi)
    assert cfg.band_rad(0.5) == pytest.approx(0.02 * np.pi)
    assert TaskConfig().band_rad(-0.5) == pytest.approx(0.01)
    assert TaskConfig(landmark_spacing_relative=False).landmark_spacing_rad(0.5) == 0.03
    with pytest.raises(ValueError, match="tolerance_span_rad"):
        TaskConfig(tolerance_span_rad=0.0)
def test_offset_turn_cancels_expected_overshoot_with_noiseless_decoders():
    # MI+ErrP of [19]: with a fixed ErrP delay and no false alarms the calibrated offset turn
    # (speed x (delay + inner-loop lag)) brings every link back to within 0.5% of its target.
    perfect = Decoders(ssvep=_perfect(), mi=_perfect(), p300=_perfect(0.36), errp=_perfect(0.3))
    _, trials = run_monte_carlo("mi_errp", SchemeParams(3, 6.0, 0.5), 4, seed=5, decoders=perfect)
    sse = np.array([ep.metrics().sse_pct for tr in trials for ep in tr])
    overshoot = np.array([ep.metrics().overshoot_pct for tr in trials for ep in tr])
    assert np.all(sse < 0.5) and np.all(overshoot > 3)  # it did overshoot, then turned back
def test_time_domain_k_over_ts_needs_all_n_p300s_and_a_settled_trace():
    p300 = Decoders().p300
    good = nominal_k_over_ts(SchemeParams(3, 2.0, 1.6, "crossing"), p300)
    assert good > 0
    assert nominal_k_over_ts(SchemeParams(3, 2.0, 0.1, "crossing"), p300) == 0.0  # 20% off
    assert nominal_k_over_ts(SchemeParams(3, 2.0, 3.0, "continuous"), p300) == 0.0  # stalls
