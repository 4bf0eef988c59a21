"""OOGNet's fast inference path (:mod:`oognet.model.inference`) returns the eager model's
detections and grasps, its inference settings are honoured, and the benchmark's side-by-side
timing and profile report what ran; on the ResNet-18 profile at 64 px."""

from __future__ import annotations

import pytest
import torch
from torch import nn
from torchvision.ops import FrozenBatchNorm2d

from oognet.evaluation.latency import PROFILE_PARTS, profile_inference, summary_lines
from oognet.model import OOGNet, oognet
from oognet.model.heads import roi_pool
from oognet.model.inference import fold_batch_norm_, optimise_for_inference
from oognet.model.profiles import profile_sizes

SIZE = 64
# 8 detections per image: the grasp branch, a ResNet deep end, runs once for each
SMALL = {"min_size": SIZE, "max_size": SIZE, "rois_per_image": 32, "rpn_post_nms_top_n": (100, 50),
         "detections_per_image": 8}


def frames(n: int = 2, seed: int = 0) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """``n`` fixed random uint8 RGB and 3-channel depth images ``(3, 64, 64)``."""
    g = torch.Generator().manual_seed(seed)
    rgb = [torch.randint(0, 256, (3, SIZE, SIZE), generator=g, dtype=torch.uint8)
           for _ in range(n)]
    depth = [torch.randint(0, 256, (1, SIZE, SIZE), generator=g, dtype=torch.uint8).expand(
        3, -1, -1).contiguous() for _ in range(n)]
    return rgb, depth


def model_with_statistics(norm: str, **kwargs: object) -> OOGNet:
    """An eval-mode model whose batch norms hold non-trivial statistics and affine terms (so
    that folding them changes the weights) and whose class scores differ clearly (so that
    float rounding cannot reorder the detections)."""
    torch.manual_seed(0)
    model = oognet(3, backbone="resnet18", pretrained=False, norm=norm, **{**SMALL, **kwargs})
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, nn.BatchNorm2d | FrozenBatchNorm2d):
            c = m.running_mean.shape[0]
            m.running_mean.copy_(0.1 * torch.randn(c, generator=g))
            m.running_var.copy_(0.5 + torch.rand(c, generator=g))
            m.weight.data.copy_(0.8 + 0.4 * torch.rand(c, generator=g))
            m.bias.data.copy_(0.1 * torch.randn(c, generator=g))
    nn.init.normal_(model.roi_heads.box_predictor.cls_score.weight, std=0.5, generator=g)
    if kwargs.get("box_head", "mlp") == "mlp":  # a bias of the 1x1 reduction (new layers: 0)
        nn.init.normal_(model.roi_heads.box_head[0].bias, std=0.5, generator=g)
    return model.eval()


def assert_same_detections(fast: list[dict[str, torch.Tensor]],
                           eager: list[dict[str, torch.Tensor]]) -> None:
    assert len(fast) == len(eager)
    for f, e in zip(fast, eager, strict=True):
        assert f.keys() == e.keys()
        assert e["boxes"].shape[0] > 0  # something to compare
        assert torch.equal(f["labels"], e["labels"])
        torch.testing.assert_close(f["boxes"], e["boxes"], rtol=1e-4, atol=1e-3)
        torch.testing.assert_close(f["scores"], e["scores"], rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(f["grasps"], e["grasps"], rtol=1e-4, atol=1e-3)


@pytest.mark.parametrize("norm", ["bn", "frozen_bn"])
@pytest.mark.parametrize("options", [{}, {"pool_reduced": False, "channels_last": False},
                                     {"fold_bn": False, "channels_last": False},
                                     {"fold_bn": False, "pool_reduced": False}],
                         ids=["all", "fold_bn", "pool_reduced", "channels_last"])
def test_fast_path_returns_the_eager_detections_and_grasps(norm, options):
    eager = model_with_statistics(norm)
    fast = optimise_for_inference(eager, **options)
    rgb, depth = frames()
    with torch.inference_mode():
        assert_same_detections(fast(rgb, depth), eager(rgb, depth))
        merged = [torch.cat([c, d]).float() / 255 for c, d in zip(rgb, depth, strict=True)]
        assert_same_detections(fast.detect(merged), eager.detect(merged))


def test_fast_path_of_the_resnet_box_head_ablation_is_the_eager_one_too():
    eager = model_with_statistics("frozen_bn", box_head="resnet")
    fast = optimise_for_inference(eager)
    assert not fast.roi_heads.pool_reduced  # no 1x1 reduction to move before the pooling
    rgb, depth = frames()
    with torch.inference_mode():
        assert_same_detections(fast(rgb, depth), eager(rgb, depth))


def test_folding_removes_every_batch_norm_and_leaves_the_model_given_unchanged():
    eager = model_with_statistics("frozen_bn")
    before = {k: v.clone() for k, v in eager.state_dict().items()}
    norms = sum(isinstance(m, FrozenBatchNorm2d) for m in eager.modules())
    fast = optimise_for_inference(eager)
    assert norms > 0
    assert not any(isinstance(m, nn.BatchNorm2d | FrozenBatchNorm2d) for m in fast.modules())
    assert not any(p.requires_grad for p in fast.parameters())
    after = eager.state_dict()
    assert after.keys() == before.keys()
    assert all(torch.equal(after[k], v) for k, v in before.items())
    assert not eager.roi_heads.pool_reduced and fast.roi_heads.pool_reduced
    assert fast.backbone.rgb_stream[0].weight.is_contiguous(memory_format=torch.channels_last)
    assert fold_batch_norm_(fast) == 0  # nothing left to fold


def test_batch_norm_in_training_mode_is_not_folded():
    model = oognet(3, backbone="resnet18", pretrained=False, norm="bn", **SMALL)
    with pytest.raises(ValueError, match="training mode"):
        fold_batch_norm_(model.train())


def test_pooling_the_reduced_map_equals_reducing_every_pooled_roi():
    """Also for ROIs reaching outside the map, where RoIAlign's samples are zero: the bias
    is added after the pooling, not pooled."""
    head = model_with_statistics("bn").roi_heads.box_head
    g = torch.Generator().manual_seed(2)
    features = {"0": torch.randn(1, 256, 8, 8, generator=g)}
    rois = [torch.tensor([[4.0, 6.0, 40.0, 30.0], [-20.0, -10.0, 30.0, 20.0],
                          [50.0, 40.0, 90.0, 80.0], [10.0, 10.0, 11.0, 11.5]])]
    pool = roi_pool()
    with torch.inference_mode():
        direct = head(pool(features, rois, [(SIZE, SIZE)]))
        reduced = head.from_reduced(pool({"0": head.reduce_map(features["0"])}, rois,
                                         [(SIZE, SIZE)]))
    torch.testing.assert_close(reduced, direct, rtol=1e-4, atol=1e-5)


def test_proposal_and_detection_caps_are_honoured():
    model = model_with_statistics("bn", rpn_post_nms_top_n=(100, 7), detections_per_image=3)
    assert model.config["detections_per_image"] == 3
    proposals: list[int] = []
    model.rpn.register_forward_hook(
        lambda _m, _i, out: proposals.extend(p.shape[0] for p in out[0]))
    rgb, depth = frames()
    with torch.inference_mode():
        out = optimise_for_inference(model)(rgb, depth)
    assert proposals == [7, 7]  # deep-copied hooks run in the fast copy too
    assert [d["boxes"].shape[0] for d in out] == [3, 3]


def test_inference_settings_have_the_documented_defaults():
    for backbone, proposals in (("resnet101", 300), ("resnet18", 100)):
        sizes = profile_sizes(backbone)
        assert sizes["rpn_post_nms_top_n"][1] == proposals
        assert sizes["detections_per_image"] == 100
    model = oognet(3, backbone="resnet18", pretrained=False)
    assert model.roi_heads.detections_per_img == 100
    assert model.rpn._post_nms_top_n["testing"] == 100


def test_profile_splits_one_call_into_its_parts():
    model = optimise_for_inference(model_with_statistics("bn"))
    profile = profile_inference(model, (SIZE, SIZE), runs=1)
    assert [p["part"] for p in profile["parts"]] == [*PROFILE_PARTS, "other"]
    parts = {p["part"]: p["ms"] for p in profile["parts"]}
    assert parts["backbone"] > 0 and parts["grasp_branch"] > 0
    assert sum(parts.values()) == pytest.approx(profile["total_ms"], abs=0.5)
    assert profile["proposals"] == 50 and profile["detections"] > 0
    assert profile["ops"] and all(o["ms"] >= 0 for o in profile["ops"])


def test_summary_puts_the_eager_lines_first_and_ends_with_the_fast_path():
    rows = [{"benchmark": "inference", "model": m, "frame": f, "median_ms": ms}
            for m, f, ms in (("oognet_resnet101", "224", 300.0),
                             ("fasterrcnn_resnet50_fpn", "224", 200.0),
                             ("oognet_resnet101_eager", "224", 900.0))]
    assert summary_lines(rows) == ["oognet_r101_eager_224: 900.0 ms", "ratio_eager_224: 4.50",
                                   "oognet_r101_224: 300.0 ms", "frcnn_r50_fpn_224: 200.0 ms",
                                   "ratio_224: 1.50"]
