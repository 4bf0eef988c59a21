"""Chapter 5 speed laws: definitions and the describing-function prediction vs simulation."""

import numpy as np
import pytest

from system.control.nonlinear import (
    relay_deadzone_df,
    relay_deadzone_law,
    relay_limit_cycle,
    saturation_law,
    saturation_slope_limit,
    simulate_law,
)

DELAY_S = 0.475
def test_law_definitions():
    law1 = relay_deadzone_law(0.5, 0.1)
    assert [law1(e) for e in (0.2, 0.1, 0.05, -0.05, -0.1, -0.3)] == [0.5, 0.5, 0, 0, -0.5, -0.5]
    law2 = saturation_law(2.0, 0.5, 0.1)
    assert law2(0.05) == pytest.approx(0.1) and law2(0.3) == 0.5 and law2(-0.3) == -0.5
    with pytest.raises(ValueError, match="gain_rad_s"):
        relay_deadzone_law(0.0, 0.1)
def test_describing_function_values():
    # N(A) = 4K/(pi A) sqrt(1 - (delta/A)^2); peak 2K/(pi delta) at A = delta sqrt 2
    assert relay_deadzone_df(np.array(0.05), 1.0, 0.1) == 0.0
    assert relay_deadzone_df(np.array(0.1 * np.sqrt(2)), 1.0, 0.1) == pytest.approx(
        2 / (np.pi * 0.1)
    )


@pytest.mark.slow
@pytest.mark.parametrize(("gain", "oscillates"), [(0.2, False), (0.5, True)])
def test_relay_limit_cycle_matches_simulation(gain, oscillates):
    lc = relay_limit_cycle(gain, 0.05, DELAY_S)
    assert lc.oscillates is oscillates
    tail = simulate_law(relay_deadzone_law(gain, 0.05), 1.0, DELAY_S, 30.0).error_rad[-1000:]
    amplitude = (tail.max() - tail.min()) / 2
    if oscillates:
        assert amplitude == pytest.approx(lc.amplitude_rad, rel=0.15)
    else:
        assert amplitude < 1e-6 and abs(tail[-1]) < 0.05  # stopped inside the dead zone


@pytest.mark.slow
def test_saturation_oscillates_only_above_gain_margin():
    alpha_max = saturation_slope_limit(DELAY_S)
    amps = []
    for alpha in (0.7 * alpha_max, 1.3 * alpha_max):
        tail = simulate_law(saturation_law(alpha, 0.5, 0.2), 1.0, DELAY_S, 30.0).error_rad[-800:]
        amps.append((tail.max() - tail.min()) / 2)
    assert amps[0] < 1e-3 < 0.05 < amps[1]
