"""RoIAlign as two matrix products per ROI (:mod:`oognet.model.separable_roi_align`) pools what
torchvision's ``roi_align`` pools, on every kind of box, map layout and size."""

from __future__ import annotations

import pytest
import torch
from torchvision.ops import MultiScaleRoIAlign, roi_align

from oognet.model.separable_roi_align import SeparableRoIPool, axis_weights, separable_roi_align

IMAGE = (104, 136)  # (h, w) px; the map is 1/8 of it: 13 x 17


def boxes_of_every_kind(n: int, seed: int) -> torch.Tensor:
    """``n`` >= 6 boxes ``(x1, y1, x2, y2)`` in image px: random ones (some partly outside the
    image), and the whole image, one smaller than a map cell, one wholly outside, one over the
    bottom-right corner, one of zero size and one wider than the image."""
    g = torch.Generator().manual_seed(seed)
    h, w = IMAGE
    xy = torch.rand(n, 2, generator=g) * torch.tensor([w, h]) * 1.3 - 10
    wh = torch.rand(n, 2, generator=g) * torch.tensor([w, h]) * 0.8
    b = torch.cat([xy, xy + wh], 1)
    b[:6] = torch.tensor([[0.0, 0.0, w, h], [24.0, 24.0, 25.6, 24.8], [-50.0, -50.0, -20.0, -20.0],
                          [w - 8.0, h - 8.0, w + 30.0, h + 30.0], [40.0, 40.0, 40.0, 40.0],
                          [-30.0, 10.0, w + 30.0, 30.0]])
    return b


@pytest.mark.parametrize("memory_format", [torch.contiguous_format, torch.channels_last])
@pytest.mark.parametrize(("output_size", "sampling_ratio"), [(14, 2), (7, 1), (5, 3)])
def test_separable_roi_align_pools_what_torchvision_pools(memory_format, output_size,
                                                          sampling_ratio):
    torch.manual_seed(0)
    features = torch.randn(2, 16, 13, 17).contiguous(memory_format=memory_format)
    boxes = [boxes_of_every_kind(30, 1), boxes_of_every_kind(7, 2)]
    expected = roi_align(features, boxes, output_size, spatial_scale=1 / 8,
                         sampling_ratio=sampling_ratio)
    pooled = separable_roi_align(features, boxes, output_size, 1 / 8, sampling_ratio)
    assert pooled.shape == expected.shape == (37, 16, output_size, output_size)
    assert pooled.is_contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(pooled, expected, rtol=1e-5, atol=1e-5)
    assert expected[2].abs().max() == 0 and pooled[2].abs().max() == 0  # wholly outside
    assert expected[0].abs().max() > 0  # and something to compare elsewhere


def test_images_without_boxes_and_no_boxes_at_all():
    features = torch.randn(3, 4, 13, 17)
    boxes = [torch.zeros(0, 4), boxes_of_every_kind(6, 3), torch.zeros(0, 4)]
    torch.testing.assert_close(separable_roi_align(features, boxes, 7, 1 / 8, 2),
                               roi_align(features, boxes, 7, 1 / 8, 2), rtol=1e-5, atol=1e-5)
    empty = separable_roi_align(features, [torch.zeros(0, 4)] * 3, 7, 1 / 8, 2)
    assert empty.shape == (0, 4, 7, 7)


def test_axis_weights_of_a_box_inside_the_map_are_averages():
    # every sample inside the map: each output row's weights sum to 1, and a box on whole
    # cells of size 2 x bins samples each cell's two neighbours at 1/4 and 3/4
    start, length = torch.tensor([2.0]), torch.tensor([6.0])
    w = axis_weights(start, length, size=12, bins=3, sampling=2)
    assert w.shape == (1, 3, 12)
    torch.testing.assert_close(w.sum(-1), torch.ones(1, 3))
    # bin 0 covers [2, 4): samples at 2.5 and 3.5 -> cells 2, 3 (0.25 + 0.25), 3 and 4 ...
    torch.testing.assert_close(w[0, 0, 2:5], torch.tensor([0.25, 0.5, 0.25]))
    assert w[0, 0, :2].sum() == 0 and w[0, 0, 5:].sum() == 0


def test_the_pool_module_equals_multiscale_roi_align_and_refuses_what_it_cannot_compute():
    pool = MultiScaleRoIAlign(["0"], 14, 2)
    features = {"0": torch.randn(2, 8, 13, 17), "other": torch.randn(2, 8, 7, 9)}
    boxes = [boxes_of_every_kind(9, 4), boxes_of_every_kind(6, 5)]
    shapes = [IMAGE, (100, 130)]  # the scale comes from the largest image: 1/8
    torch.testing.assert_close(SeparableRoIPool(pool)(features, boxes, shapes),
                               pool(features, boxes, shapes), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="sampling ratio"):
        SeparableRoIPool(MultiScaleRoIAlign(["0"], 14, 0))
    with pytest.raises(ValueError, match="one feature map"):
        SeparableRoIPool(MultiScaleRoIAlign(["0", "1"], 14, 2))
    with pytest.raises(ValueError, match="sampling_ratio must be positive"):
        separable_roi_align(features["0"], boxes, 14, 1 / 8, 0)
    with pytest.raises(ValueError, match="1 box lists for 2 feature maps"):
        separable_roi_align(features["0"], boxes[:1], 14, 1 / 8, 2)
