"""The engine comparison of the fast path's heavy parts (:mod:`oognet.evaluation.engine_parts`):
every part is found, fed the input it gets in a real call, and computes in ONNX Runtime and
compiled by inductor what eager torch computes."""

from __future__ import annotations

import importlib.util
import os
import shutil

import pytest
import torch

from oognet.evaluation.engine_parts import compare_parts, engine_copies, part_inputs, parts_total
from oognet.model import oognet
from oognet.model.inference import heavy_parts, optimise_for_inference

ENGINE_NEEDS = {
    "onnxruntime": pytest.mark.skipif(
        not all(importlib.util.find_spec(m) for m in ("onnxruntime", "onnxscript")),
        reason="needs the onnx extra"),
    "inductor": pytest.mark.skipif(
        not shutil.which(os.environ.get("CXX", "g++")), reason="inductor needs a C++ compiler"),
}

SIZE = 64
PARTS = ["rgb_stream", "depth_stream", "rpn_conv", "box_head", "grasp_trunk"]


@pytest.fixture(scope="module")
def fast_model_and_frame():
    torch.manual_seed(0)
    model = oognet(3, backbone="resnet18", pretrained=False, min_size=SIZE, max_size=SIZE,
                   rois_per_image=32, rpn_post_nms_top_n=(100, 20), detections_per_image=4)
    nn_init = torch.Generator().manual_seed(1)
    torch.nn.init.normal_(model.roi_heads.box_predictor.cls_score.weight, std=0.5,
                          generator=nn_init)  # detections above the score threshold
    g = torch.Generator().manual_seed(2)
    rgb = torch.randint(0, 256, (3, SIZE, SIZE), generator=g, dtype=torch.uint8)
    depth = torch.randint(0, 256, (1, SIZE, SIZE), generator=g, dtype=torch.uint8).expand(
        3, -1, -1).contiguous()
    return optimise_for_inference(model.eval()), rgb, depth


def test_part_inputs_are_those_of_a_real_call(fast_model_and_frame):
    model, rgb, depth = fast_model_and_frame
    inputs = part_inputs(model, rgb, depth)
    assert list(inputs) == list(heavy_parts(model)) == PARTS
    assert inputs["rgb_stream"].shape[:2] == (1, 3)
    assert inputs["box_head"].shape[1:] == (model.roi_heads.box_head[0].out_channels, 7, 7)
    assert inputs["grasp_trunk"].shape[0] >= 1  # one ROI per detection
    assert not any(h for owner, key in heavy_parts(model).values()
                   for h in getattr(owner, key)._forward_pre_hooks.values())  # hooks removed


@pytest.mark.parametrize("engine", [pytest.param(e, marks=m) for e, m in ENGINE_NEEDS.items()])
def test_engine_computes_what_torch_computes(fast_model_and_frame, engine):
    model, rgb, depth = fast_model_and_frame
    before = {k: v.clone() for k, v in model.state_dict().items()}
    rows = compare_parts(model, rgb, depth, engine=engine, runs=2, warmup=1, threads=1)
    after = model.state_dict()
    assert before.keys() == after.keys()
    assert all(torch.equal(v, after[k]) for k, v in before.items())  # the model is unchanged
    assert [r["part"] for r in rows] == PARTS
    for r in rows:
        assert r["engine"] == engine
        assert r["max_rel_diff"] < 1e-4, r  # float32 in both engines: rounding only
        assert r["torch_median_ms"] >= 0 and r["engine_median_ms"] > 0
        assert r["speedup"] > 0
    total = parts_total(rows)
    assert total["engine"] == engine
    assert total["torch_median_ms"] == pytest.approx(sum(r["torch_median_ms"] for r in rows))
    assert total["max_rel_diff"] == max(r["max_rel_diff"] for r in rows)


def test_an_unknown_engine_is_refused(fast_model_and_frame):
    with pytest.raises(ValueError, match="engine must be one of.*'tvm'"):
        engine_copies(fast_model_and_frame[0], "tvm")
