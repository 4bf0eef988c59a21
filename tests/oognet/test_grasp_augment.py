"""Augmentation (4.6.2) moves images, masks, boxes and grasp rectangles together."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from oognet.data.augment import AugmentConfig, augment, warp_grasps
from oognet.metrics.rectangle import grasp_corners

H, W = 120, 160
GEOMETRY_ONLY = AugmentConfig(rotation_deg=180, translation_frac=0.1, background_prob=0.0,
                              hue_deg=0, saturation=(1, 1), illumination=(1, 1), rgb_noise_std=0,
                              depth_noise_std_m=0)


def _sample() -> dict:
    rng = np.random.default_rng(0)
    mask = np.zeros((H, W), np.uint8)
    mask[40:80, 60:75] = 1  # an L-shaped object
    mask[65:80, 75:110] = 1
    texture = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    grasps = np.array([[67.5, 55.0, 30.0, 8.0, 0.0], [95.0, 72.5, 25.0, 6.0, -math.pi / 2]])
    ys, xs = np.nonzero(mask)
    return {"rgb": texture, "depth_m": np.full((H, W), 0.8, np.float32), "image_id": 1,
            "target": {"boxes": np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]],
                                         np.float32),
                       "labels": np.array([1]), "masks": mask[None], "ann_ids": np.array([1]),
                       "grasps": grasps, "grasp_object": np.array([0, 0])}}


def _covered(mask: np.ndarray, rgb: np.ndarray, grasp: np.ndarray) -> tuple[int, np.ndarray]:
    """Object pixels under a grasp rectangle, and their mean colour."""
    poly = np.zeros(mask.shape, np.uint8)
    cv2.fillPoly(poly, [np.rint(grasp_corners(grasp)[0] - 0.5).astype(np.int32)], 1)
    under = (poly > 0) & (mask > 0)
    return int(under.sum()), rgb[under].mean(axis=0)


@pytest.mark.parametrize("seed", range(6))
def test_augmented_rectangles_cover_the_same_object_pixels(seed):
    s = _sample()
    out = augment(s, np.random.default_rng(seed), GEOMETRY_ONLY)
    t = out["target"]
    assert len(t["grasps"]) == 2 and t["grasp_object"].tolist() == [0, 0]
    ys, xs = np.nonzero(t["masks"][0])
    np.testing.assert_array_equal(t["boxes"][0], [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
    assert abs(int(t["masks"][0].sum()) - int(s["target"]["masks"][0].sum())) < 0.05 * 675
    for before, after in zip(s["target"]["grasps"], t["grasps"], strict=True):
        n0, c0 = _covered(s["target"]["masks"][0], s["rgb"], before[None])
        n1, c1 = _covered(t["masks"][0], out["rgb"], after[None])
        assert abs(n1 - n0) <= 0.1 * n0  # same object area under the rectangle ...
        assert np.abs(c1 - c0).max() < 12  # ... and the same texture (random: mean 127 ± 74)


def test_rotation_turns_theta():
    # cv2 turns +90° counter-clockwise on screen; with y down a grasp at θ = 30° (clockwise)
    # ends at 30° − 90° = −60°, and its centre (80, 60) = image centre stays.
    m = cv2.getRotationMatrix2D(((W - 1) / 2, (H - 1) / 2), 90.0, 1.0)
    g = warp_grasps(np.array([[80.0, 60.0, 20.0, 5.0, math.radians(30)]]), m)
    np.testing.assert_allclose(g[0], [80.0, 60.0, 20.0, 5.0, math.radians(-60)], atol=1e-9)
    # a point 10 px right of the centre goes 10 px up
    g = warp_grasps(np.array([[90.0, 60.0, 20.0, 5.0, 0.0]]), m)
    np.testing.assert_allclose(g[0, :2], [80.0, 50.0], atol=1e-9)


def test_colour_changes_leave_geometry_alone():
    colour_only = AugmentConfig(rotation_deg=0, translation_frac=0, background_prob=1.0)
    s = _sample()
    out = augment(s, np.random.default_rng(1), colour_only)
    np.testing.assert_array_equal(out["target"]["masks"], s["target"]["masks"])
    np.testing.assert_allclose(out["target"]["grasps"], s["target"]["grasps"], atol=1e-9)
    assert not np.array_equal(out["rgb"], s["rgb"])
    assert not np.array_equal(out["depth_m"], s["depth_m"])  # depth noise


def test_augmentation_is_deterministic_per_seed():
    a = augment(_sample(), np.random.default_rng(5), AugmentConfig())
    b = augment(_sample(), np.random.default_rng(5), AugmentConfig())
    np.testing.assert_array_equal(a["rgb"], b["rgb"])
    np.testing.assert_array_equal(a["target"]["grasps"], b["target"]["grasps"])
