"""Mamdani controller of section 3.4.1 against hand-worked inferences and scikit-fuzzy."""

import numpy as np
import pytest

from system.control.fuzzy import MamdaniController, sugeno_displacement_rad, trimf

pytestmark = pytest.mark.unit


def test_single_rule_fires_gives_centroid_of_triangle():
    # e = 0.1 rad: only SMALL POSITIVE (peak 0.1) fires with alpha = 1, so the inference is the
    # whole SP triangle (0, 0.1, 0.25) whose centroid is (0 + 0.1 + 0.25) / 3.
    c = MamdaniController()
    alphas = c.firing_strengths(0.1)
    assert alphas == {"LN": 0.0, "SN": 0.0, "NZ": 0.0, "SP": 1.0, "LP": 0.0}
    assert c.displacement_rad(0.1) == pytest.approx(0.35 / 3, abs=1e-4)


def test_two_rules_min_max_by_hand():
    # e = 0.05: NZ (-0.1, 0, 0.1) -> 0.5 and SP (0, 0.1, 0.25) -> 0.5.
    c = MamdaniController()
    alphas = c.firing_strengths(0.05)
    assert alphas["NZ"] == pytest.approx(0.5) and alphas["SP"] == pytest.approx(0.5)
    y = c.universe
    expected = np.maximum(
        np.minimum(0.5, trimf(y, -0.1, 0, 0.1)), np.minimum(0.5, trimf(y, 0, 0.1, 0.25))
    )
    np.testing.assert_allclose(c.inference(0.05), expected)
    # The aggregate is a 0.5-high plateau on [-0.05, 0.175], a rising foot on [-0.1, -0.05]
    # (NZ) and a falling foot on [0.175, 0.25] (SP). Areas and centroids of the three pieces:
    pieces = [(0.5 * 0.225, 0.0625), (0.5 * 0.05 / 2, -0.05 - 0.05 / 3), (0.5 * 0.075 / 2, 0.2)]
    area = sum(a for a, _ in pieces)
    centroid = sum(a * x for a, x in pieces) / area  # = 0.0692
    assert c.displacement_rad(0.05) == pytest.approx(centroid, abs=1e-4)


def test_symmetry_and_zero():
    c = MamdaniController()
    assert c.displacement_rad(0.0) == pytest.approx(0.0, abs=1e-12)
    for e in (0.03, 0.12, 0.3):
        assert c.displacement_rad(-e) == pytest.approx(-c.displacement_rad(e), abs=1e-9)
        assert np.sign(c.displacement_rad(e)) == 1


def test_matches_scikit_fuzzy():
    skfuzzy = pytest.importorskip("skfuzzy")
    c = MamdaniController()
    for e in (-0.4, -0.17, 0.02, 0.07, 0.2):
        mu = c.inference(e)
        assert c.displacement_rad(e) == pytest.approx(
            skfuzzy.defuzz(c.universe, mu, "centroid"), abs=1e-6
        )
        sp = skfuzzy.trimf(c.universe, [0.0, 0.1, 0.25])
        alpha = skfuzzy.interp_membership(c.universe, sp, e)
        assert c.firing_strengths(e)["SP"] == pytest.approx(alpha, abs=1e-3)


def test_sugeno_variant():
    c = MamdaniController()
    assert sugeno_displacement_rad(c, 0.05) == pytest.approx(0.05)  # (0.5*0 + 0.5*0.1) / 1


def test_bad_limit():
    with pytest.raises(ValueError, match="limit_rad"):
        MamdaniController(limit_rad=0)


def test_large_errors_are_corrected_without_overshooting_the_landmark():
    # Output LP is the triangle (0.1, 0.25, 0.4): at e >= 0.25 only LP fires with alpha = 1, so
    # the displacement is that triangle's centroid 0.25; at the 0.2 rad landmark SP (1/3) and
    # LP (2/3) fire and the CoG stays near 0.2 (0.34 with the error sets' trapezoid).
    c = MamdaniController()
    for e in (0.3, 0.5):
        assert c.displacement_rad(e) == pytest.approx(0.25, abs=1e-3)
    assert 0.2 <= c.displacement_rad(0.2) < 0.22
