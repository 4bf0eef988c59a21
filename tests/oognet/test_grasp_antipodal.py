"""Antipodal grasp labels and the Kinect-like depth noise, on hand-made masks and depths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oognet.sim.antipodal import antipodal_grasps
from oognet.sim.camera import DepthNoise, add_depth_noise

FX = 525.0


def _bar() -> np.ndarray:
    mask = np.zeros((100, 100), bool)
    mask[40:60, 30:70] = True  # 40 px long (x), 20 px wide (y)
    return mask


def test_bar_grasps_match_the_gripper_geometry():
    mask, depth = _bar(), np.full((100, 100), 0.85)
    g = antipodal_grasps(mask, np.zeros_like(mask), depth, FX, np.random.default_rng(0))
    px_per_m = FX / 0.85
    across = 20 + 2 * 0.008 * px_per_m  # 20 px span + 8 mm clearance each side = 29.88 px
    along = 40 + 2 * 0.008 * px_per_m  # 49.88 px, still under the 85 mm stroke (52.5 px)
    assert len(g) >= 2
    for x, y, w, h, t in g:
        assert mask[int(y), int(x)]
        assert h == pytest.approx(0.02 * px_per_m)  # 20 mm plates
        if abs(abs(t) - math.pi / 2) < 1e-9:  # closing along y, across the bar
            assert w == pytest.approx(across)
        else:
            assert t == pytest.approx(0.0) and w == pytest.approx(along)
    assert any(abs(t) > 1 for t in g[:, 4]) and any(abs(t) < 1e-9 for t in g[:, 4])


def test_no_grasp_closes_into_a_neighbour_or_beyond_the_stroke():
    mask, depth = _bar(), np.full((100, 100), 0.85)
    others = np.zeros_like(mask)
    others[40:60, 70:80] = True  # a neighbour against the bar's right end
    g = antipodal_grasps(mask, others, depth, FX, np.random.default_rng(0))
    assert len(g) and np.all(np.abs(np.abs(g[:, 4]) - math.pi / 2) < 1e-9)  # only across
    # at 1.2 m the bar is 40 px / (525 / 1.2 px/m) = 91 mm long: over the 85 mm stroke, so
    # only grasps across it (20 px = 46 mm, + 16 mm clearance) remain
    far = np.full((100, 100), 1.2)
    g = antipodal_grasps(mask, np.zeros_like(mask), far, FX, np.random.default_rng(0))
    assert len(g) and np.all(np.abs(g[:, 4]) > math.radians(45))
    assert np.all(g[:, 2] <= 0.085 * FX / 1.2)


def test_kinect_noise_grows_with_distance_and_leaves_holes_at_edges():
    rng = np.random.default_rng(0)
    depth = np.full((200, 200), 1.0)
    depth[:, 100:] = 2.0
    noisy = add_depth_noise(depth, rng, DepthNoise(dropout_prob=0.0))
    # σ = 1.425e-3 z², plus 1 mm quantisation (variance 1/12 mm²)
    for cols, z in ((slice(0, 90), 1.0), (slice(110, 200), 2.0)):
        expected = math.hypot(1.425e-3 * z ** 2, 1e-3 / math.sqrt(12))
        assert np.nanstd(noisy[:, cols]) == pytest.approx(expected, rel=0.1)
    assert np.isnan(noisy[:, 98:102]).mean() > 0.4  # the 1 m step loses pixels
    assert not np.isnan(noisy[:, :90]).any()
