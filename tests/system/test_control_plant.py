"""Plant, inner loop (eqs. 2.18-2.20) and brain controller (eqs. 2.3-2.17) checks."""

import numpy as np
import pytest

from system.control.brain_controller import (
    BrainControllerParams,
    impulse_laplace_exact,
    laplace_numeric,
    mental_tf,
    velocity_laplace_exact,
    velocity_laplace_pade,
    velocity_profile,
)
from system.control.plant import inner_loop_tf, motor_tf, tachometer_gain


def test_motor_matches_eq_2_18():
    m = motor_tf()
    np.testing.assert_allclose(m.num[0][0], [0.01])
    np.testing.assert_allclose(m.den[0][0], [0.005, 0.06, 0.1001])
    np.testing.assert_allclose(np.sort(m.poles().real), [-9.997, -2.0], atol=5e-3)


def test_tachometer_gain_and_inner_loop_eq_2_20():
    assert tachometer_gain() == pytest.approx(0.5)
    g = inner_loop_tf()
    num, den = g.num[0][0], g.den[0][0]
    np.testing.assert_allclose(num / den[0], [12.0, 30.0], rtol=1e-9)  # 12 (s + 2.5)
    np.testing.assert_allclose(den / den[0], [1.0, 18.0, 35.0], atol=0.03)
    np.testing.assert_allclose(g.zeros().real, [-2.5])
    assert g.dcgain() == pytest.approx(30 / 35, rel=1e-3)


@pytest.mark.parametrize(("n", "t_s", "lam", "dt_s"), [(1, 1.0, 0.5, 0.0), (3, 2.0, 1.0, 0.4)])
def test_eq_2_17_poles_and_zero(n, t_s, lam, dt_s):
    p = BrainControllerParams(n, t_s, lam, dt_s)
    g = mental_tf(2.0, p)
    t1 = t_s + dt_s
    np.testing.assert_allclose(np.sort(g.poles().real), np.sort([-2 / t_s, -(lam + 2 / (n * t1))]))
    np.testing.assert_allclose(g.zeros().real, [-2 / (n * t1)])
    assert g.num[0][0][0] == pytest.approx(4.0)  # 2 v0


def test_velocity_profile_follows_algorithm_1():
    p = BrainControllerParams(3, 1.0, 0.5)
    t = np.array([0.0, 0.5, 1.5, 2.5, 3.5])
    v = velocity_profile(t, 2.0, p)
    expected = [-2.0, -2 * np.exp(-0.25), 2 * np.exp(-0.75), -2 * np.exp(-1.25), 0.0]
    np.testing.assert_allclose(v, expected)


@pytest.mark.parametrize("n", [1, 3, 5])
@pytest.mark.parametrize("s", [0.3, 1.0, 2.5])
def test_laplace_of_simulated_profile_matches_eq_2_10(n, s):
    p = BrainControllerParams(n, 1.5, 0.4, 0.1)
    t = np.linspace(0, n * p.t1_s + 1, 400_001)
    numeric = laplace_numeric(t, velocity_profile(t, 1.3, p), s)
    assert numeric == pytest.approx(velocity_laplace_exact(s, 1.3, p).real, rel=2e-3)


def test_pade_form_agrees_where_approximation_holds():
    # (s + lambda) T1 << 1: eq. 2.11 ~ eq. 2.10 and G(s) of eq. 2.17 ~ V/X.
    p = BrainControllerParams(3, 0.2, 0.1)
    s = 0.05
    v_exact = velocity_laplace_exact(s, 1.0, p)
    assert velocity_laplace_pade(s, 1.0, p) == pytest.approx(v_exact.real, rel=0.02)
    g_exact = v_exact / impulse_laplace_exact(s, p)
    g_pade = complex(mental_tf(1.0, p)(s))
    assert g_pade.real == pytest.approx(g_exact.real, rel=0.02)
    # ... and they visibly differ once (s + lambda) T1 is no longer small.
    q = BrainControllerParams(3, 3.0, 0.5)
    assert abs(velocity_laplace_pade(2.0, 1.0, q) - velocity_laplace_exact(2.0, 1.0, q)) > 0.05


def test_bad_parameters_name_the_argument():
    with pytest.raises(ValueError, match="n must be"):
        BrainControllerParams(0, 1.0, 0.5)
    with pytest.raises(ValueError, match="interval_s"):
        BrainControllerParams(1, -1.0, 0.5)
