"""Stability range of the outer loop (section 2.3.3)."""

import control as ct
import numpy as np
import pytest

from system.control.brain_controller import BrainControllerParams
from system.control.stability import (
    CLOSEST_READING,
    best_decay,
    block_diagram_readings,
    closed_loop,
    delay_reproducing,
    is_stable,
    k_over_ts,
    least_damping,
    outer_open_loop,
    root_contour,
    root_locus,
    stability_boundary,
    stable_gain_range,
)


@pytest.mark.parametrize(("n", "t_s", "lam"), [(3, 1.0, 0.5), (1, 2.0, 1.0), (5, 3.0, 0.2)])
def test_stable_and_unstable_gain_either_side_of_margin(n, t_s, lam):
    p = BrainControllerParams(n, t_s, lam)
    k_max = stable_gain_range(p)
    assert np.isfinite(k_max) and k_max > 0
    assert is_stable(p, 0.98 * k_max)
    assert not is_stable(p, 1.02 * k_max)
    # At the margin a closed-loop pair sits on the imaginary axis.
    assert np.min(np.abs(closed_loop(p, k_max).poles().real)) < 1e-6


def test_model_margin_for_thesis_example():
    # The thesis quotes 0 < K < 23.56 for n=3, T=1, lambda=0.5; Fig. 2.6 as specified gives 53.09.
    p = BrainControllerParams(3, 1.0, 0.5)
    assert stable_gain_range(p) == pytest.approx(53.09, abs=0.01)
    readings = block_diagram_readings(p)
    assert readings["G Gin/s (Fig. 2.6, Kt=0.5)"] == pytest.approx(53.09, abs=0.01)
    assert all(v > 0 for v in readings.values())


def test_margin_grows_with_lambda():
    ks = [stable_gain_range(BrainControllerParams(3, 1.0, lam)) for lam in (0.1, 0.5, 1.0, 2.0)]
    assert np.all(np.diff(ks) > 0)


def test_root_contour_shape_and_k_over_ts():
    p = BrainControllerParams(3, 1.0, 0.5)
    poles = root_contour(p, [0.1, 0.5, 1.0], gain_k=5.0)
    assert poles.shape == (3, 5)  # 2 controller + 2 inner-loop poles + integrator
    k, ts, ratio = k_over_ts(p, v0=2.5)
    assert k == 5.0  # K = 2 v0 (section 2.3.3)
    assert 0 < ts < 100 and ratio == pytest.approx(k / ts)
    k_dc, ts_dc, _ = k_over_ts(p, v0=2.5, gain="dc")
    assert k_dc == pytest.approx(2 * 2.5 * (2 / 3) / (2 * (0.5 + 2 / 3)))  # G(0) of eq. 2.17
    assert ts_dc == ts
    with pytest.raises(ValueError, match="gain"):
        k_over_ts(p, gain="nope")


def test_lambda_rule_picks_the_fastest_settling_lambda_at_fixed_k():
    # with K = 2 v0 fixed, max K/Ts is min Ts; an unstable lambda (K beyond K_max) scores 0
    lams = [0.1, 0.3, 0.6, 1.0, 2.0]
    lam, ratios = best_decay(3, 2.0, lams, v0=2.5)
    ts = [k_over_ts(BrainControllerParams(3, 2.0, x), 2.5)[1] for x in lams]
    assert lam == lams[int(np.argmin(ts))] and ratios.max() == pytest.approx(5.0 / min(ts))
    _, unstable = best_decay(3, 3.0, [0.1], v0=7.0)  # K = 14 > K_max = 12.2
    assert unstable[0] == 0.0


def test_transport_delay_reproducing_the_quoted_range():
    p = BrainControllerParams(3, 1.0, 0.5)
    delay = delay_reproducing(p, 23.56)
    assert 0.07 < delay < 0.08
    loop = outer_open_loop(p) * ct.tf(*ct.pade(delay, 6))
    assert ct.stability_margins(loop)[0] == pytest.approx(23.56, rel=1e-6)
    readings = block_diagram_readings(p)
    assert readings[CLOSEST_READING] == pytest.approx(25.19, abs=0.01)
    assert readings["K = v0 (loop gain 2K)"] == pytest.approx(53.09 / 2, abs=0.01)


@pytest.mark.parametrize(("n", "t_s"), [(1, 1.0), (3, 2.0), (5, 3.0)])
def test_root_locus_crosses_the_imaginary_axis_at_the_margin(n, t_s):
    p = BrainControllerParams(n, t_s, 0.5)
    k_max, w = stability_boundary(outer_open_loop(p))
    loci = root_locus(p, [0.0, 5.0, 0.99 * k_max, 1.01 * k_max])
    np.testing.assert_allclose(
        np.sort_complex(loci[0]), np.sort_complex(outer_open_loop(p).poles())
    )
    np.testing.assert_allclose(
        np.sort_complex(loci[1]), np.sort_complex(closed_loop(p, 5.0).poles()), atol=1e-9
    )
    assert loci[2].real.max() < 0 < loci[3].real.max()
    crossing = closed_loop(p, k_max).poles()
    assert np.min(np.abs(crossing - 1j * w)) < 1e-6  # the pair sits at +- j w


def test_least_damping_and_its_growth_along_the_lambda_contour():
    # a pole pair at -1 +- j has damping 1/sqrt(2); real poles only give 1
    assert least_damping(np.array([-1 + 1j, -1 - 1j, -3])) == pytest.approx(2**-0.5)
    assert least_damping(np.array([-1.0, -2.0])) == 1.0
    # 2.3.3: relative stability improves with lambda (at K = 5, every (n, T) of the grid)
    for n in (1, 3, 5):
        for t_s in (1.0, 2.0, 3.0):
            poles = root_contour(BrainControllerParams(n, t_s, 0.1), [0.1, 0.5, 1, 2, 3], 5.0)
            assert np.all(np.diff([least_damping(row) for row in poles]) > 0)
