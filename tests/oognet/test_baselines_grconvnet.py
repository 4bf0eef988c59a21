"""GR-ConvNet (Kumra et al. 2020) and the shared parts of the dense baselines: input builders,
target rendering, post-processing, the training loop, and an overfit of one scene."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch import Tensor, nn

from oognet.baselines.common import (
    GraspModel,
    build_input,
    predict_grasps,
    scale_grasps,
    train_grasp_model,
)
from oognet.baselines.grconvnet import GRConvNet, decode_maps, grasp_map_loss, render_targets
from oognet.metrics.rectangle import angle_difference_rad, correct_matrix


def _sample(h: int = 24, w: int = 32, grasps: list[list[float]] | None = None) -> dict:
    """A Sample as GraspDataset gives it: rgb (3, H, W) and depth3 uint8, target grasps."""
    rgb = torch.arange(3 * h * w, dtype=torch.int64).reshape(3, h, w).remainder(200).to(
        torch.uint8) + 10
    depth = torch.full((3, h, w), 128, dtype=torch.uint8)
    g = torch.tensor(grasps or [[16.0, 12.0, 10.0, 4.0, 0.3]], dtype=torch.float32)
    return {"rgb": rgb, "depth3": depth, "image_id": 1,
            "target": {"grasps": g, "grasp_object": torch.zeros(len(g), dtype=torch.int64)}}


def test_output_shapes_and_input_checks():
    model = GRConvNet(in_channels=4, channels=4)
    maps = model(torch.rand(2, 4, 32, 32))
    assert maps.shape == (2, 4, 32, 32)
    assert isinstance(model, GraspModel)
    with pytest.raises(ValueError, match="multiples of 4"):
        model(torch.rand(1, 4, 30, 30))
    with pytest.raises(ValueError, match=r"\(N, 4, S, S\)"):
        model(torch.rand(1, 3, 32, 32))
    with pytest.raises(ValueError, match="plate_height_frac"):
        GRConvNet(plate_height_frac=0.0)
    # the paper's width: 3 convolutions, 5 residual blocks, 3 transposed convolutions
    paper = GRConvNet(in_channels=4, channels=32)
    assert len(paper.residual) == 5 and len(paper.down) == 3 and len(paper.up) == 3
    assert 1.8e6 < sum(p.numel() for p in paper.parameters()) < 2.0e6


def test_render_targets_on_a_hand_made_rectangle():
    # Axis-aligned: centre (16, 16), opening 18 px along x, plates 6 px along y.
    t = render_targets(torch.tensor([[16.0, 16.0, 18.0, 6.0, 0.0]]), 32)
    q, cos, sin, width = t
    assert t.shape == (4, 32, 32)
    # valid centres: |x - 16| <= 3 (centre third of 18 px), |y - 16| <= 3 -> 6 x 6 pixels
    assert q.sum() == 36 and q[13:19, 13:19].eq(1).all()
    assert q[16, 12] == 0 and q[16, 19] == 0   # pixel centres 12.5 and 19.5: |u| = 3.5
    assert cos[16, 16] == 1 and sin[16, 16] == 0 and width[16, 16] == pytest.approx(18 / 32)
    assert t[:, 0, 0].eq(0).all() and t[:, 31, 31].eq(0).all()   # far away: all maps 0

    theta = math.pi / 6
    t = render_targets(torch.tensor([[20.0, 12.0, 24.0, 8.0, theta]]), 32)
    assert t[0, 12, 20] == 1   # the pixel holding the centre
    assert t[1, 12, 20] == pytest.approx(math.cos(2 * theta))
    assert t[2, 12, 20] == pytest.approx(math.sin(2 * theta))
    assert t[3, 12, 20] == pytest.approx(24 / 32)
    assert t[:, 28, 4].eq(0).all()


def test_render_targets_small_overlapping_and_empty():
    # A rectangle smaller than a pixel still marks the pixel holding its centre.
    t = render_targets(torch.tensor([[5.3, 7.8, 1.0, 0.5, 0.4]]), 16)
    assert t[0].sum() == 1 and t[0, 7, 5] == 1
    # Overlap: each pixel takes the rectangle whose centre is nearest.
    t = render_targets(torch.tensor([[10.0, 8.0, 24.0, 4.0, 0.0],
                                     [14.0, 8.0, 24.0, 4.0, math.pi / 2]]), 24)
    assert t[1, 8, 11] == 1 and t[1, 8, 12] == -1   # centres 11.5 (nearer 10), 12.5 (14)
    assert render_targets(torch.zeros((0, 5)), 8).eq(0).all()


def test_loss_pixel_mean_and_balanced_on_hand_values():
    targets = torch.zeros(1, 4, 4, 4)
    targets[0, :, 1, 1] = torch.tensor([1.0, -1.0, 0.0, 0.5])   # one valid pixel of 16
    maps = torch.zeros(1, 4, 4, 4)
    maps[0, 0] = 0.5   # Q 0.5 everywhere: smooth-L1 0.125 per pixel
    paper = grasp_map_loss(maps, targets)
    assert paper["loss_quality"] == pytest.approx(0.125)
    assert paper["loss_cos"] == pytest.approx(0.5 / 16)   # |error| 1 on one pixel: 0.5
    assert paper["loss_sin"] == 0 and paper["loss_width"] == pytest.approx(0.125 / 16)
    balanced = grasp_map_loss(maps, targets, balanced=True)
    assert balanced["loss_quality"] == pytest.approx(0.125)   # 0.5 (0.125 + 0.125)
    assert balanced["loss_cos"] == pytest.approx(0.25)        # 0.5 (0.5 + 0)
    assert balanced["loss_width"] == pytest.approx(0.0625)    # 0.5 (0.125 + 0)
    empty = grasp_map_loss(maps, torch.zeros_like(targets), balanced=True)
    assert empty["loss_quality"] == pytest.approx(0.125) and empty["loss_cos"] == 0
    model = GRConvNet(in_channels=3, channels=4, balanced_loss=True).eval()
    images, grasps = torch.rand(1, 3, 16, 16), [torch.tensor([[8.0, 8.0, 9.0, 3.0, 0.0]])]
    with torch.no_grad():
        expected = grasp_map_loss(model(images), render_targets(grasps[0], 16)[None], True)
        for name, value in model.loss(images, grasps).items():
            assert float(value) == pytest.approx(float(expected[name]))


def test_decode_recovers_known_rectangles_from_perfect_maps():
    size, plate = 64, 5.0
    gt = torch.tensor([[20.0, 18.0, 21.0, plate, 0.4],
                       [44.0, 40.0, 15.0, plate, -1.2],
                       [16.0, 48.0, 12.0, plate, math.pi / 2 - 0.01]])
    grasps, scores = decode_maps(render_targets(gt, size)[None], plate / size)[0]
    assert len(grasps) == 3 and scores.min() > 0.5
    for g in gt:
        k = torch.argmin(torch.linalg.norm(grasps[:, :2] - g[:2], dim=1))
        found = grasps[k]
        assert torch.linalg.norm(found[:2] - g[:2]) < 1.5
        assert angle_difference_rad(float(found[4]), float(g[4])) < 0.02
        assert found[2] == pytest.approx(float(g[2]), abs=1.0)
        assert found[3] == pytest.approx(plate)
    assert correct_matrix(grasps.numpy(), gt.numpy()).any(axis=0).all()
    empty, empty_scores = decode_maps(torch.zeros(1, 4, 16, 16), 0.1)[0]
    assert empty.shape == (0, 5) and empty_scores.shape == (0,)


def test_build_input_letterboxes_each_modality():
    s = _sample(h=24, w=32)
    for modality, channels in (("rgb", 3), ("rgd", 3), ("rgbd", 4)):
        x, scale = build_input(s, modality, 16)
        assert x.shape == (channels, 16, 16) and scale == 0.5
        assert x[:, 12:].eq(0).all() and x.min() >= 0 and x.max() <= 1   # padded bottom
    x, _ = build_input(s, "rgd", 16)
    assert torch.allclose(x[2, :12], torch.full((12, 16), 128 / 255))   # blue -> depth
    x, _ = build_input(s, "rgbd", 16)
    assert torch.allclose(x[3, :12], torch.full((12, 16), 128 / 255))
    with pytest.raises(ValueError, match="modality must be one of"):
        build_input(s, "depth", 16)
    g = scale_grasps(torch.tensor([[8.0, 4.0, 2.0, 1.0, 0.3]]), 2.0)
    assert g.tolist() == [[16.0, 8.0, 4.0, 2.0, pytest.approx(0.3)]]


class _FixedModel(nn.Module):
    """A GraspModel that always predicts one grasp at input pixel (8, 4)."""

    def __init__(self) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.zeros(()))

    def loss(self, images: Tensor, grasps: list[Tensor]) -> dict[str, Tensor]:
        return {"loss": (self.w - 1) ** 2}

    def predict(self, images: Tensor) -> list[tuple[Tensor, Tensor]]:
        g = torch.tensor([[8.0, 4.0, 2.0, 1.0, 0.3]])
        return [(g, torch.tensor([0.9])) for _ in images]


def test_predict_grasps_returns_stored_image_pixels():
    (grasps, scores), = predict_grasps(_FixedModel(), [_sample(h=24, w=32)], "rgb", 16)
    assert grasps.tolist() == [[16.0, 8.0, 4.0, 2.0, pytest.approx(0.3)]]
    assert scores.tolist() == [pytest.approx(0.9)]


def test_training_loop_is_seeded_and_works_for_any_grasp_model():
    data = [_sample(h=32, w=32, grasps=[[10.0 + i, 12.0, 12.0, 4.0, 0.2 * i]]) for i in range(3)]

    def run() -> list[float]:
        torch.manual_seed(0)
        model = GRConvNet(in_channels=3, channels=4)
        return train_grasp_model(model, data, "rgd", 32, epochs=2, lr=1e-3, batch_size=2,
                                 seed=0, progress=False)

    history = run()
    assert len(history) == 2 and all(math.isfinite(v) for v in history)
    assert run() == history
    fixed = _FixedModel()
    losses = train_grasp_model(fixed, data, "rgb", 16, epochs=3, lr=0.1, batch_size=3, seed=0,
                               progress=False)
    assert losses[-1] < losses[0] and not fixed.training
    with pytest.raises(TypeError, match="torch.nn.Module"):
        train_grasp_model(object(), data, "rgb", 16, 1, 1e-3, 1, 0, progress=False)


def test_tiny_grconvnet_overfits_one_scene():
    torch.manual_seed(0)
    size = 64
    image = torch.full((1, 4, size, size), 0.2)
    image[:, :, 24:40, 14:46] = 0.9   # one object, 32 x 16 px
    gt = torch.tensor([[32.0, 32.0, 30.0, 10.0, math.pi / 2],
                       [22.0, 32.0, 30.0, 10.0, math.pi / 2]])
    model = GRConvNet(in_channels=4, channels=8, plate_height_frac=10 / size)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(150):
        loss = sum(model.loss(image, [gt]).values())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert np.mean(losses[-10:]) < 0.05 * losses[0], (losses[0], losses[-10:])
    model.eval()
    with torch.no_grad():
        grasps, scores = model.predict(image)[0]
    assert scores[0] > 0.5
    assert correct_matrix(grasps[:1].numpy(), gt.numpy()).any()   # the best grasp is right
