"""Mamdani controller of section 3.4.1 against hand-worked inferences and scikit-fuzzy."""

import numpy as np
import pytest

from system.control.fuzzy import (
    MamdaniController,
    landmark_offsets_rad,
    sugeno_displacement,
    trimf,
)


def test_single_rule_fires_gives_centroid_of_its_output_set():
    # u = 1 spacing: only SMALL POSITIVE (peak 1) fires, alpha = 1; the inference is the whole
    # SP output triangle (0, 1, 2), centroid 1.
    c = MamdaniController()
    assert c.firing_strengths(1.0) == {"LN": 0.0, "SN": 0.0, "NZ": 0.0, "SP": 1.0, "LP": 0.0}
    assert c.displacement(1.0) == pytest.approx(1.0, abs=1e-4)
    # u = 5: only LARGE POSITIVE (saturated) fires; output LP (2, 3, 4) has centroid 3
    assert c.displacement(5.0) == pytest.approx(3.0, abs=1e-4)


def test_two_rules_min_max_by_hand():
    # u = 0.5: NZ (-1, 0, 1) -> 0.5, SP (0, 1, 3) -> 0.5.
    c = MamdaniController()
    alphas = c.firing_strengths(0.5)
    assert alphas["NZ"] == pytest.approx(0.5) and alphas["SP"] == pytest.approx(0.5)
    y = c.universe
    expected = np.maximum(np.minimum(0.5, trimf(y, -1, 0, 1)), np.minimum(0.5, trimf(y, 0, 1, 2)))
    np.testing.assert_allclose(c.inference(0.5), expected)
    # The aggregate is a 0.5-high plateau on [-0.5, 1.5] with feet on [-1, -0.5] and [1.5, 2]:
    # symmetric about 0.5, so the centre of gravity is 0.5.
    assert c.displacement(0.5) == pytest.approx(0.5, abs=1e-4)
    # u = 1.5: SP (0, 1, 3) -> 0.75, LP (rising 1 -> 3) -> 0.25. Pieces of the union:
    # SP clipped at 0.75 on [0, 2]: plateau [0.75, 1.25]; LP clipped at 0.25 on [2, 4].
    # SP part: triangle area 1 minus the cut top 0.25^2 * 1 = 0.9375, centroid 1.
    # LP part beyond x = 2: trapezoid of height 0.25 on [2, 4] with feet [2, 2.25] and
    # [3.75, 4]: area 0.25 * (2 + 1.5) / 2 = 0.4375, centroid 3 (symmetric);
    # SP's right foot and LP's left foot overlap only at x = 2 (both 0 there).
    area = 0.9375 + 0.4375
    centroid = (0.9375 * 1 + 0.4375 * 3) / area
    assert c.displacement(1.5) == pytest.approx(centroid, abs=2e-3)


@pytest.mark.parametrize("u", [0, 1, 2, 3, -1, -2, -3])
def test_unit_gain_on_the_landmark_grid(u):
    # readings on the grid (integers) give back the reading: one correction lands on target
    c = MamdaniController()
    assert c.displacement(float(u)) == pytest.approx(float(u), abs=1e-4)


def test_symmetry_scaling_and_saturation():
    c = MamdaniController()
    for e in (0.3, 1.2, 2.5, 4.0):
        assert c.displacement(-e) == pytest.approx(-c.displacement(e), abs=1e-9)
    assert c.displacement_rad(0.04, 0.02) == pytest.approx(0.04, abs=1e-5)  # 2 spacings
    assert c.displacement(6.0) == pytest.approx(3.0, abs=1e-4)


def test_matches_scikit_fuzzy():
    skfuzzy = pytest.importorskip("skfuzzy")
    c = MamdaniController()
    for e in (-4.0, -1.7, 0.2, 0.7, 2.0):
        mu = c.inference(e)
        assert c.displacement(e) == pytest.approx(
            skfuzzy.defuzz(c.universe, mu, "centroid"), abs=1e-6
        )
        sp = skfuzzy.trimf(c.universe, [0.0, 1.0, 3.0])
        alpha = skfuzzy.interp_membership(c.universe, sp, e)
        assert c.firing_strengths(e)["SP"] == pytest.approx(alpha, abs=1e-3)


def test_sugeno_variant():
    c = MamdaniController()
    assert sugeno_displacement(c, 0.5) == pytest.approx(0.5)  # (0.5 * 0 + 0.5 * 1) / 1
    assert sugeno_displacement(c, 2.0) == pytest.approx(2.0)  # (0.5 * 1 + 0.5 * 3) / 1


def test_landmarks_regular_and_validation():
    np.testing.assert_allclose(landmark_offsets_rad(0.02, 2), [-0.04, -0.02, 0, 0.02, 0.04])
    with pytest.raises(ValueError, match="spacing_rad"):
        landmark_offsets_rad(0.0, 3)
    with pytest.raises(ValueError, match="limit"):
        MamdaniController(limit=3)
