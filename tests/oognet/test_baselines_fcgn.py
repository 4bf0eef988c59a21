"""FCGN baseline (Zhou et al. 2018; thesis Table 4.4): shapes, oriented-anchor coding, angle
matching, loss with hard negatives, rotated NMS, weights loading and a tiny overfit, on the
ResNet-18 profile with hand-drawn scenes.

Shapes: N images, (Hf, Wf) the stride-16 map, k anchor angles, G grasps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torchvision.models import resnet18

from oognet.baselines.fcgn import (
    FCGN,
    anchor_angles,
    decode,
    encode,
    fcgn_loss,
    match_anchors,
    oriented_anchors,
    rotated_nms,
    wrap_angle,
)
from oognet.metrics.rectangle import angle_difference_rad, is_grasp_correct


@pytest.fixture(autouse=True)
def seeded() -> None:
    """Every test starts from torch seed 0 (one thread comes from conftest.py)."""
    torch.manual_seed(0)


def bar_scene(size: int, bars: list[tuple[float, float, float, tuple[float, float, float]]],
              ) -> tuple[torch.Tensor, torch.Tensor]:
    """A dark ``(3, size, size)`` image in [0, 1] with coloured 60 × 12 px bars ``(cx, cy,
    angle_rad, rgb)`` and one grasp across the middle of each, ``(G, 5)``."""
    img = torch.full((3, size, size), 0.15)
    yy, xx = torch.meshgrid(torch.arange(size) + 0.5, torch.arange(size) + 0.5, indexing="ij")
    grasps = []
    for cx, cy, ang, rgb in bars:
        u = (xx - cx) * math.cos(ang) + (yy - cy) * math.sin(ang)
        v = -(xx - cx) * math.sin(ang) + (yy - cy) * math.cos(ang)
        img[:, (u.abs() < 30) & (v.abs() < 6)] = torch.tensor(rgb)[:, None]
        grasps.append([cx, cy, 24.0, 10.0, ang + math.pi / 2])  # opening across the bar
    g = torch.tensor(grasps)
    g[:, 4] = wrap_angle(g[:, 4])
    return img, g


@pytest.mark.parametrize("size", [128, 160])
def test_output_shapes_resnet18(size: int) -> None:
    model = FCGN("resnet18", pretrained=False)
    images = torch.rand(2, 3, size, size)
    logits, offsets = model(images)
    cells = size // 16
    assert logits.shape == (2, cells, cells, 6, 2)
    assert offsets.shape == (2, cells, cells, 6, 5)
    model.eval()
    out = model.predict(images)
    assert len(out) == 2
    for grasps, scores in out:
        assert grasps.shape == (len(scores), 5) and 0 < len(scores) <= 100
        assert torch.isfinite(grasps).all() and (grasps[:, 2:4] > 0).all()
        assert ((scores >= 0) & (scores <= 1)).all()
        assert (scores[:-1] >= scores[1:]).all()
        assert (grasps[:, 4] >= -math.pi / 2).all() and (grasps[:, 4] < math.pi / 2).all()


def test_anchor_angles_and_size() -> None:
    assert torch.allclose(torch.rad2deg(anchor_angles(6)),
                          torch.tensor([-75.0, -45.0, -15.0, 15.0, 45.0, 75.0]), atol=1e-4)
    assert torch.allclose(torch.rad2deg(anchor_angles(3)),  # the paper's Fig. 1c
                          torch.tensor([-60.0, 0.0, 60.0]), atol=1e-4)
    model = FCGN("resnet18", pretrained=False)
    assert model.anchor_size_px((320, 320)) == pytest.approx(54.0)  # the paper's setting
    assert model.anchor_size_px((160, 200)) == pytest.approx(27.0)  # shorter side
    fixed = FCGN("resnet18", pretrained=False, anchor_size=30.0, anchor_reference_px=None)
    assert fixed.anchor_size_px((160, 160)) == 30.0
    anchors = oriented_anchors((8, 10), (128, 160), 6, 27.0)
    assert anchors.shape == (8, 10, 6, 5)
    assert anchors[2, 3, 4].tolist() == pytest.approx([56.0, 40.0, 27.0, 27.0, math.pi / 4])


def test_encode_decode_round_trip() -> None:
    k = 6
    anchors = oriented_anchors((8, 8), (128, 128), k, 21.6).reshape(-1, 5)
    idx = torch.tensor([0, 13, 100, 383])
    a = anchors[idx]
    gt = torch.stack([a[:, 0] + torch.tensor([3.0, -7.5, 0.0, 7.9]),
                      a[:, 1] + torch.tensor([-2.0, 4.0, 7.0, -8.0]),
                      torch.tensor([24.0, 5.0, 60.0, 21.6]),
                      torch.tensor([10.0, 3.0, 15.0, 40.0]),
                      a[:, 4] + torch.deg2rad(torch.tensor([10.0, -14.9, 0.0, 14.0]))], dim=1)
    gt[:, 4] = wrap_angle(gt[:, 4])
    t = encode(gt, a, k)
    assert t[:, 4].abs().max() <= 0.5  # matched angles are within half a spacing
    assert t[0].tolist() == pytest.approx([3 / 21.6, -2 / 21.6, math.log(24 / 21.6),
                                           math.log(10 / 21.6), 10 / 30], abs=1e-5)
    back = decode(t, a, k)
    assert torch.allclose(back[:, :4], gt[:, :4], atol=1e-4)
    assert angle_difference_rad(back[:, 4].numpy(), gt[:, 4].numpy()).max() < 1e-5
    assert torch.allclose(encode(a, a, k), torch.zeros_like(a), atol=1e-6)  # anchor = 0 offset
    extreme = decode(torch.tensor([[0.0, 0.0, -200.0, 200.0, 0.0]]), a[:1], k)
    assert torch.isfinite(extreme).all() and (extreme[:, 2:4] > 0).all()  # clipped t_w, t_h


def test_matching_cell_and_angle() -> None:
    grasps = torch.tensor([
        [37.0, 21.0, 24.0, 10.0, math.radians(50.0)],   # cell (1, 2), nearest 45° -> a = 4
        [100.0, 70.0, 24.0, 10.0, math.radians(88.0)],  # cell (4, 6), 75° (13°) not -75° (17°)
        [100.0, 70.0, 24.0, 10.0, math.radians(-88.0)],  # same cell, -75° -> a = 0
        [127.9, 0.0, 24.0, 10.0, math.radians(-20.0)],  # edge: cell (0, 7), -15° -> a = 2
    ])
    matched = match_anchors(grasps, (8, 8), (128, 128), 6)
    assert matched.shape == (8, 8, 6)
    assert matched[1, 2, 4] == 0 and matched[4, 6, 5] == 1
    assert matched[4, 6, 0] == 2 and matched[0, 7, 2] == 3
    assert (matched >= 0).sum() == 4
    # Two rectangles on one anchor: the one nearer the cell centre (40, 24) wins.
    both = torch.tensor([[33.0, 17.0, 24.0, 10.0, 0.8], [41.0, 23.0, 20.0, 8.0, 0.7]])
    m = match_anchors(both, (8, 8), (128, 128), 6)
    assert m[1, 2, 4] == 1 and (m >= 0).sum() == 1
    assert (match_anchors(torch.zeros(0, 5), (8, 8), (128, 128), 6) == -1).all()


def test_loss_hard_negatives_by_hand() -> None:
    """One positive: cross-entropy over it and the 16 hardest negatives (max(3·1, 16))."""
    logits = torch.randn(1, 8, 8, 6, 2)
    offsets = torch.randn(1, 8, 8, 6, 5)
    anchors = oriented_anchors((8, 8), (128, 128), 6, 21.6)
    gt = torch.tensor([[37.0, 21.0, 24.0, 10.0, math.radians(50.0)]])
    out = fcgn_loss(logits, offsets, anchors, [gt], (128, 128))
    labels = torch.zeros(8, 8, 6, dtype=torch.long)
    labels[1, 2, 4] = 1
    ce = F.cross_entropy(logits.reshape(-1, 2), labels.flatten(), reduction="none")
    neg = ce[labels.flatten() == 0].topk(16).values
    assert out["loss_cls"].item() == pytest.approx(((ce[labels.flatten() == 1].sum()
                                                    + neg.sum()) / 17).item(), rel=1e-5)
    target = encode(gt, anchors[1, 2, 4][None], 6)
    reg = F.smooth_l1_loss(offsets[0, 1, 2, 4][None], target, reduction="sum")
    assert out["loss_reg"].item() == pytest.approx(reg.item(), rel=1e-5)
    assert set(out) == {"loss_cls", "loss_reg"}  # the training loop minimises their sum
    weighted = fcgn_loss(logits, offsets, anchors, [gt], (128, 128), reg_weight=2.0)
    assert weighted["loss_reg"].item() == pytest.approx(2 * reg.item(), rel=1e-5)


def test_loss_without_grasps_is_finite_and_has_no_regression() -> None:
    model = FCGN("resnet18", pretrained=False)
    out = model.loss(torch.rand(2, 3, 128, 128), [torch.zeros(0, 5), torch.zeros(0, 5)])
    assert torch.isfinite(out["loss_cls"]) and out["loss_cls"] > 0
    assert out["loss_reg"].item() == 0.0
    sum(out.values()).backward()
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)
    assert model.reg.weight.grad is not None and model.reg.weight.grad.abs().sum() == 0


def test_rotated_nms() -> None:
    grasps = torch.tensor([[10.0, 10, 20, 10, 0.0], [11, 10, 20, 10, 0.05],  # near duplicates
                           [50, 50, 20, 10, 0.0],  # far away
                           [10, 10, 20, 10, math.pi / 2 - 0.01]])  # crossed: IoU ≈ 1/3
    keep = rotated_nms(grasps, torch.tensor([0.9, 0.8, 0.7, 0.95]), 0.5)
    assert keep.tolist() == [3, 0, 2]
    assert rotated_nms(grasps, torch.tensor([0.9, 0.8, 0.7, 0.95]), 0.5, max_keep=2).tolist() \
        == [3, 0]
    assert rotated_nms(torch.zeros(0, 5), torch.zeros(0), 0.5).numel() == 0


def test_input_validation() -> None:
    model = FCGN("resnet18", pretrained=False)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        model(torch.full((1, 3, 64, 64), 255.0))
    with pytest.raises(ValueError, match="3, H, W"):
        model(torch.rand(1, 4, 64, 64))
    with pytest.raises(ValueError, match="in_channels must be 3"):
        FCGN("resnet18", in_channels=4)
    with pytest.raises(ValueError, match="backbone must be one of"):
        FCGN("resnet34")
    with pytest.raises(ValueError, match="2 grasp tensors for 1 images"):
        model.loss(torch.rand(1, 3, 64, 64), [torch.zeros(0, 5)] * 2)


def test_weights_loading(tmp_path) -> None:
    missing = tmp_path / "resnet18.pth"
    with pytest.raises(FileNotFoundError, match=r"resnet18\.pth.*pretrained=False"):
        FCGN("resnet18", pretrained=True, weights_path=missing)
    with pytest.raises(FileNotFoundError, match="no weights_path"):
        FCGN("resnet18", pretrained=True)
    with pytest.raises(ValueError, match="pretrained=False"):
        FCGN("resnet18", pretrained=False, weights_path=missing)
    reference = resnet18(weights=None)
    torch.save(reference.state_dict(), missing)
    model = FCGN("resnet18", pretrained=True, weights_path=missing)
    assert torch.equal(model.features[0].weight, reference.conv1.weight)
    assert torch.equal(model.features[6][0].conv1.weight, reference.layer3[0].conv1.weight)


@pytest.mark.parametrize("backbone", ["resnet50", "resnet101"])
def test_paper_backbones_construct(backbone: str) -> None:
    model = FCGN(backbone, pretrained=False).eval()
    logits, offsets = model(torch.rand(1, 3, 64, 64))
    assert logits.shape == (1, 4, 4, 6, 2) and offsets.shape == (1, 4, 4, 6, 5)
    assert model.features[-1][-1].conv3.out_channels == 1024  # layer3, stride 16
    grasps, scores = model.predict(torch.rand(1, 3, 64, 64))[0]
    assert len(scores) > 0 and (grasps[:, 2:4] > 0).all() and torch.isfinite(grasps).all()


def test_overfits_two_scenes() -> None:
    """A random-start ResNet-18 FCGN learns two fixed scenes: each image's top prediction passes
    the rectangle metric, and every ground truth is found among its top-G predictions."""
    scenes = [bar_scene(96, [(32, 30, 0.0, (0.9, 0.2, 0.2)),
                             (70, 62, math.pi / 2, (0.2, 0.8, 0.3))]),
              bar_scene(96, [(48, 48, math.pi / 4, (0.3, 0.3, 0.9))])]
    images = torch.stack([s[0] for s in scenes])
    gts = [s[1] for s in scenes]
    model = FCGN("resnet18", pretrained=False)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    first = None
    for _ in range(45):
        loss = sum(model.loss(images, gts).values())
        first = first if first is not None else loss.item()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < 0.05 * first
    model.eval()
    for (grasps, scores), gt in zip(model.predict(images), gts, strict=True):
        assert scores[0] > 0.5
        assert is_grasp_correct(grasps[:1].numpy(), gt.numpy())
        top = grasps[: len(gt)].numpy()
        assert all(is_grasp_correct(top, g[None]) for g in gt.numpy().astype(np.float64))
