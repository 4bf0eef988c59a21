"""Closed-loop simulation: dynamics, Algorithm 1 events, schemes."""

import numpy as np
import pytest

from system.control.decoders import DecoderModel
from system.control.simulation import (
    SCHEMES,
    Decoders,
    EventDetector,
    LinkDynamics,
    ProposedController,
    SchemeParams,
    TaskConfig,
    make_controller,
    run_monte_carlo,
    simulate_link,
)


def _perfect(latency_s: float = 0.0) -> DecoderModel:
    return DecoderModel("perfect", tpr=1.0, fpr=0.0, latency_mean_s=latency_s)


@pytest.mark.unit
def test_link_dynamics_step_matches_inner_loop_dc_gain():
    link = LinkDynamics(0.01)
    for _ in range(300):
        link.step(1.0)
    assert link.velocity_rad_s == pytest.approx(30 / 35.02, rel=1e-3)  # G_in(0)


@pytest.mark.unit
def test_proposed_reverses_at_each_p300_and_stops_after_n():
    cfg = TaskConfig(hold_s=1.0)
    rng = np.random.default_rng(0)
    ctrl = ProposedController(0.8, 3, 0.5, 1.0, EventDetector(_perfect(0.3), rng), cfg.dt_s)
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
    # the speed law is v0 e^(-lambda t) (eq. 2.3): magnitude just before the first event
    i0 = int(np.searchsorted(ep.t_s, ep.events_s[0]))
    assert abs(ep.velocity_ref_rad_s[i0 - 1]) == pytest.approx(
        ctrl.v0 * np.exp(-0.5 * ep.t_s[i0 - 1]), rel=1e-6
    )


@pytest.mark.unit
def test_unknown_scheme_is_rejected():
    with pytest.raises(ValueError, match="scheme must be"):
        make_controller(
            "nope", 1.0, SchemeParams(), Decoders(), TaskConfig(), np.random.default_rng(0)
        )


@pytest.mark.integration
def test_monte_carlo_is_seeded_and_schemes_run():
    a, _ = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 3, seed=7)
    b, _ = run_monte_carlo("proposed", SchemeParams(3, 2.0, 0.5), 3, seed=7)
    assert a.__repr__() == b.__repr__()  # (nan != nan, so compare the printed values)
    for scheme in SCHEMES:
        s, trials = run_monte_carlo(scheme, SchemeParams(3, 2.0, 0.5), 2, seed=1)
        assert s.n_links == 6 and 0 <= s.sr_pct <= 100
        assert all(np.isfinite(ep.position_rad).all() for trial in trials for ep in trial)


@pytest.mark.integration
def test_perfect_decoders_fuzzy_scheme_ends_within_landmark_resolution():
    perfect = Decoders(ssvep=_perfect(), mi=_perfect(), p300=_perfect(0.36), errp=_perfect(0.3))
    _, trials = run_monte_carlo("fuzzy", SchemeParams(3, 3.0, 0.5), 5, seed=3, decoders=perfect)
    final_err = np.array([ep.target_rad - ep.position_rad[-1] for tr in trials for ep in tr])
    # the ErrP stop alone leaves ~0.1-0.4 rad; landmarks 0.02 rad apart near the target bound
    # what the fuzzy corrections can resolve
    assert np.all(np.abs(final_err) < 0.03)


@pytest.mark.integration
def test_offset_turn_cancels_expected_overshoot_with_noiseless_decoders():
    # MI+ErrP of [19]: with a fixed ErrP delay and no false alarms the calibrated offset turn
    # (speed x (delay + inner-loop lag)) brings every link back to within 0.5% of its target.
    perfect = Decoders(ssvep=_perfect(), mi=_perfect(), p300=_perfect(0.36), errp=_perfect(0.3))
    _, trials = run_monte_carlo("mi_errp", SchemeParams(3, 6.0, 0.5), 4, seed=5, decoders=perfect)
    sse = np.array([ep.metrics().sse_pct for tr in trials for ep in tr])
    overshoot = np.array([ep.metrics().overshoot_pct for tr in trials for ep in tr])
    assert np.all(sse < 0.5) and np.all(overshoot > 3)  # it did overshoot, then turned back
