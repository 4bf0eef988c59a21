"""OOGNet's fast inference path (:mod:`oognet.model.inference`) returns the eager model's
detections and grasps, its inference settings are honoured, and the benchmark's side-by-side
timing and profile report what ran; on the ResNet-18 profile at 64 px."""

from __future__ import annotations

import copy
import warnings

import pytest
import torch
from torch import nn
from torchvision.ops import FrozenBatchNorm2d

from oognet.evaluation.latency import PROFILE_PARTS, profile_inference, summary_lines
from oognet.model import OOGNet, inference, oognet
from oognet.model.heads import roi_pool
from oognet.model.inference import (
    LowPrecision,
    OneDnnLinear,
    SplitRoIPool,
    fold_batch_norm_,
    heavy_parts,
    onednn_linear_,
    optimise_for_inference,
)
from oognet.model.onnx_engine import OnnxRuntimePart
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
                                     {"fold_bn": False, "pool_reduced": False},
                                     {"fold_bn": False, "pool_reduced": False,
                                      "channels_last": False, "separable_pooling": False},
                                     {"fold_bn": False, "pool_reduced": False,
                                      "channels_last": False, "onednn_linear": False}],
                         ids=["all", "fold_bn", "pool_reduced", "channels_last", "onednn_linear",
                              "separable_pooling"])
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


@pytest.mark.parametrize("workers", [2, 3])
def test_split_pooling_returns_the_pooled_features_bit_for_bit(workers):
    """Two images with different box counts: every chunk runs the same kernel, and the
    features come back image by image, box by box."""
    g = torch.Generator().manual_seed(3)
    features = {"0": torch.randn(2, 16, 8, 8, generator=g)}
    boxes = [torch.rand(7, 2, generator=g) * 30, torch.rand(4, 2, generator=g) * 30]
    boxes = [torch.cat([b, b + 5 + 20 * torch.rand(b.shape, generator=g)], 1) for b in boxes]
    shapes = [(SIZE, SIZE), (SIZE, SIZE)]
    pool = roi_pool()
    with torch.inference_mode():
        direct = pool(features, boxes, shapes)
        split = SplitRoIPool(pool, workers)(features, boxes, shapes)
        few = SplitRoIPool(pool, workers)(features, [boxes[0][:1], boxes[1][:1]], shapes)
    assert split.shape == (11, 16, 14, 14)
    assert torch.equal(split, direct)
    assert torch.equal(few, pool(features, [boxes[0][:1], boxes[1][:1]], shapes))
    with pytest.raises(ValueError, match="workers"):
        SplitRoIPool(pool, 0)


def test_fast_path_with_split_pooling_on_two_threads_is_the_eager_model(monkeypatch):
    eager = model_with_statistics("bn")
    fast = optimise_for_inference(eager, separable_pooling=False)
    assert isinstance(fast.roi_heads.box_roi_pool, SplitRoIPool)
    monkeypatch.setattr(fast.roi_heads.box_roi_pool, "workers", 2)
    rgb, depth = frames()
    with torch.inference_mode():
        assert_same_detections(fast(rgb, depth), eager(rgb, depth))


@pytest.mark.parametrize("box_head", ["mlp", "resnet"])
def test_bfloat16_runs_the_heavy_parts_in_bfloat16_and_returns_float32(box_head):
    eager = model_with_statistics("frozen_bn", box_head=box_head)
    fast = optimise_for_inference(eager, precision="bfloat16")
    low = [m for m in fast.modules() if isinstance(m, LowPrecision)]
    assert len(low) == 5  # two streams, RPN conv, class/box features, grasp trunk
    assert all(p.dtype == torch.bfloat16 for m in low for p in m.parameters())
    assert fast.roi_heads.box_predictor.cls_score.weight.dtype == torch.float32
    assert eager.backbone.rgb_stream[0].weight.dtype == torch.float32  # the original is kept
    rgb, depth = frames()
    with torch.inference_mode():
        out = fast(rgb, depth)
        # each part within bfloat16's rounding of its float32 original (8 significant bits)
        x = torch.randn(2, 3, SIZE, SIZE, generator=torch.Generator().manual_seed(4))
        folded = optimise_for_inference(eager)
        low_out, ref = fast.backbone.rgb_stream(x), folded.backbone.rgb_stream(x)
    assert low_out.dtype == torch.float32
    assert ((low_out - ref).norm() / ref.norm()).item() < 0.03
    assert all(d["boxes"].dtype == d["grasps"].dtype == torch.float32 and d["boxes"].shape[0]
               for d in out)
    with pytest.raises(ValueError, match="precision must be one of"):
        optimise_for_inference(eager, precision="float16")


@pytest.mark.parametrize("fast_kernels", [True, False])
def test_bfloat16_warns_once_on_a_cpu_without_fast_bfloat16(monkeypatch, fast_kernels):
    monkeypatch.setattr(inference, "cpu_has_fast_bfloat16", lambda: fast_kernels)
    inference._warn_slow_bfloat16.cache_clear()
    part = LowPrecision(nn.Conv2d(3, 4, 3), torch.bfloat16)
    x = torch.randn(1, 3, 8, 8)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        part(x)
        part(x)
    slow = [w for w in caught if "without fast bfloat16 kernels" in str(w.message)]
    assert len(slow) == (0 if fast_kernels else 1)
    assert all(w.category is RuntimeWarning for w in slow)
    inference._warn_slow_bfloat16.cache_clear()


def test_summary_puts_the_bfloat16_lines_after_each_frames_lines():
    rows = [{"benchmark": "inference", "model": m, "frame": f, "median_ms": ms}
            for m, f, ms in (("oognet_resnet101", "224", 300.0),
                             ("fasterrcnn_resnet50_fpn", "224", 200.0),
                             ("oognet_resnet101_bf16", "224", 250.0),
                             ("oognet_resnet101", "480x640", 800.0),
                             ("oognet_resnet101_bf16", "480x640", 500.0))]
    assert summary_lines(rows) == ["oognet_r101_224: 300.0 ms", "frcnn_r50_fpn_224: 200.0 ms",
                                   "ratio_224: 1.50", "oognet_r101_bf16_224: 250.0 ms",
                                   "ratio_bf16_224: 1.25", "oognet_r101_480x640: 800.0 ms",
                                   "oognet_r101_bf16_480x640: 500.0 ms"]


def test_min_score_runs_the_grasp_branch_only_on_the_detections_kept():
    eager = model_with_statistics("bn")
    rgb, depth = frames()
    with torch.inference_mode():
        ref = eager(rgb, depth)
    # midway between two of the scores near the middle, at least 1e-3 apart: float rounding
    # of the fast path cannot cross it
    ordered = torch.cat([d["scores"] for d in ref]).sort(descending=True).values.tolist()
    i = next(i for i in range(len(ordered) // 2, len(ordered) - 1)
             if ordered[i] - ordered[i + 1] > 1e-3)
    threshold = (ordered[i] + ordered[i + 1]) / 2
    fast = optimise_for_inference(eager, min_score=threshold)
    grasped: list[int] = []
    fast.roi_heads.grasp_head.register_forward_hook(
        lambda _m, inputs, _o: grasped.append(int(inputs[0].shape[0])))
    with torch.inference_mode():
        out = fast(rgb, depth)
    kept = [{k: v[d["scores"] >= threshold] for k, v in d.items()} for d in ref]
    assert_same_detections(out, kept)
    assert grasped == [sum(d["boxes"].shape[0] for d in kept)]
    assert grasped[0] < sum(d["boxes"].shape[0] for d in ref)  # fewer deep ends run


@pytest.mark.parametrize("box_head", ["mlp", "resnet"])
def test_onnxruntime_engine_returns_the_eager_detections_and_grasps(box_head):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    eager = model_with_statistics("frozen_bn", box_head=box_head)
    fast = optimise_for_inference(eager, engine="onnxruntime")
    parts = [getattr(owner, key) for owner, key in heavy_parts(fast).values()]
    assert len(parts) == 5 and all(isinstance(p, OnnxRuntimePart) for p in parts)
    rgb, depth = frames()
    with torch.inference_mode():
        assert_same_detections(fast(rgb, depth), eager(rgb, depth))
        # another frame size, so other map sizes and counts: the exported shapes are free
        rgb2, depth2 = (torch.nn.functional.interpolate(x[None].float(), size=(80, 96))
                        .to(torch.uint8)[0] for x in (rgb[0], depth[0]))
        assert_same_detections(fast([rgb2], [depth2]), eager([rgb2], [depth2]))
    with pytest.raises(TypeError, match="cannot be copied"):
        copy.deepcopy(fast)


def test_onnxruntime_engine_refuses_what_it_cannot_run():
    eager = model_with_statistics("frozen_bn")
    with pytest.raises(ValueError, match="engine must be one of"):
        optimise_for_inference(eager, engine="tensorrt")
    with pytest.raises(ValueError, match="runs float32"):
        optimise_for_inference(eager, engine="onnxruntime", precision="bfloat16")


def _ops_run(fn) -> set[str]:
    """The names of the operators ``fn()`` runs on the CPU."""
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        fn()
    return {e.key for e in prof.key_averages()}


@pytest.mark.skipif(not torch.backends.mkldnn.is_available(), reason="torch built without oneDNN")
def test_onednn_linear_computes_what_linear_computes_in_onednn():
    torch.manual_seed(0)
    linear = nn.Linear(96, 40)
    layer = OneDnnLinear.from_linear(linear)
    assert layer.weight is linear.weight and layer.bias is linear.bias
    x = torch.randn(7, 96)
    with torch.inference_mode():
        torch.testing.assert_close(layer(x), linear(x), rtol=1e-5, atol=1e-5)
        assert "mkldnn::_linear_pointwise" in _ops_run(lambda: layer(x))
        # other dtypes and shapes take nn.Linear's path, with the same result
        torch.testing.assert_close(layer(x[None]), linear(x[None]), rtol=1e-5, atol=1e-5)
        assert "mkldnn::_linear_pointwise" not in _ops_run(lambda: layer(x[None]))
        bf16 = copy.deepcopy(layer).to(torch.bfloat16)
        assert bf16(x.bfloat16()).dtype == torch.bfloat16
    x.requires_grad_(True)
    layer(x).sum().backward()  # needs gradients: nn.Linear's path, which has them
    assert x.grad is not None and linear.weight.grad is not None


@pytest.mark.skipif(not torch.backends.mkldnn.is_available(), reason="torch built without oneDNN")
def test_fast_path_runs_every_linear_layer_of_the_heads_through_onednn():
    eager = model_with_statistics("frozen_bn")
    n_linear = sum(type(m) is nn.Linear for m in eager.roi_heads.modules())
    assert n_linear >= 5  # two FC layers of the class/box head, its predictor, the grasp FCs
    fast = optimise_for_inference(eager)
    assert sum(isinstance(m, OneDnnLinear) for m in fast.roi_heads.modules()) == n_linear
    assert not any(type(m) is nn.Linear for m in fast.modules())
    assert onednn_linear_(fast) == 0  # nothing left to replace
    assert sum(type(m) is nn.Linear for m in eager.roi_heads.modules()) == n_linear  # unchanged
    rgb, depth = frames()
    with torch.inference_mode():
        assert "mkldnn::_linear_pointwise" in _ops_run(lambda: fast(rgb, depth))
