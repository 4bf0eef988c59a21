"""OOGNet's checkpoint, TorchScript export and grasp-detector loader: the program and the
loader reproduce the eager model, the loader preprocesses as the dataset does (4.6.2) and
returns its documented fields, bad files fail clearly, writes are atomic.

Shapes: H x W the input image; ResNet-18 profile at 64 px so that each test is quick.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from oognet.data.dataset import GraspDataset
from oognet.data.format import DatasetWriter
from oognet.model import (
    GraspDetector,
    ObjectGrasp,
    OOGNet,
    export_oognet,
    fit_target_stats,
    load_grasp_detector,
    load_oognet,
    oognet,
    save_oognet,
)
from oognet.model.export import (
    CHECKPOINT_FORMAT,
    detector_inputs,
    read_checkpoint,
)
from oognet.model.inference import BATCH_NORMS, LowPrecision
from oognet.model.onnx_engine import OnnxRuntimePart

H, W = 60, 80
NAMES = ["mug", "duck"]
# Few proposals at test time: the grasp branch runs a ResNet deep end per detection.
SMALL = {"min_size": 64, "max_size": 96, "rois_per_image": 32, "rpn_post_nms_top_n": (100, 8)}



def frame(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A camera frame: a red block on a grey table, depth in metres with NaN holes."""
    rng = np.random.default_rng(seed)
    rgb = np.full((H, W, 3), 110, np.uint8)
    rgb[15:40, 20:50] = (200, 30, 30)
    rgb = np.clip(rgb + rng.integers(-10, 10, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.full((H, W), 0.9, np.float32)
    depth[15:40, 20:50] = 0.82
    depth[rng.random((H, W)) < 0.05] = np.nan
    return rgb, depth


@pytest.fixture(scope="module")
def model() -> OOGNet:
    """A random-weight model with fitted (non-default) target statistics, in eval mode."""
    torch.manual_seed(0)
    net = oognet(2, backbone="resnet18", pretrained=False, class_names=NAMES, **SMALL)
    target = {"boxes": torch.tensor([[20.0, 15.0, 50.0, 40.0]]), "labels": torch.tensor([1]),
              "grasps": torch.tensor([[35.0, 27.0, 20.0, 6.0, 0.3], [30.0, 25.0, 14.0, 5.0, 1.2]]),
              "grasp_object": torch.tensor([0, 0])}
    net.set_target_stats(fit_target_stats([target], net.roi_heads.grasp_coder))
    return net.eval()


@pytest.fixture(scope="module")
def files(model: OOGNet, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("export")
    run_config = {"experiment_name": "oognet_cpu", "seed": 0}
    return {"checkpoint": save_oognet(model, out / "oognet.pt", run_config=run_config),
            "program": export_oognet(model, out / "oognet.ts", example_size=(H, W),
                                     run_config=run_config)}


def eager_detections(model: OOGNet, rgb: np.ndarray, depth: np.ndarray) -> dict[str, torch.Tensor]:
    c, d = detector_inputs(rgb, depth)
    with torch.no_grad():
        return model([c], [d])[0]


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:FutureWarning")
def test_program_reproduces_the_eager_model(model, files):
    program = torch.jit.load(str(files["program"]))
    for seed in (0, 1):
        c, d = detector_inputs(*frame(seed))
        with torch.no_grad():
            (a,), (b,) = model([c], [d]), program([c], [d])
        assert a["boxes"].shape[0] > 0  # the comparison covers grasps, not only empty outputs
        assert a.keys() == b.keys() == {"boxes", "labels", "scores", "grasps"}
        for key in a:
            torch.testing.assert_close(b[key], a[key], atol=1e-5, rtol=1e-5)
    # the two atomic writes left their final files only, no temporary sibling
    assert sorted(p.name for p in files["program"].parent.iterdir()) == ["oognet.pt",
                                                                         "oognet.ts"]


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:FutureWarning")
@pytest.mark.parametrize("ablation", [{"box_head": "resnet"}, {"grasp_output": "agnostic"},
                                      {"angle_encoding": "bins"}, {"grasp_output": "cells"}])
def test_ablations_export_too(model, tmp_path, ablation):
    torch.manual_seed(0)
    net = oognet(2, backbone="resnet18", pretrained=False, class_names=NAMES, **ablation,
                 **SMALL)
    for name in ("box_mean", "box_std", "grasp_mean", "grasp_std"):  # the fixture's statistics
        ours = getattr(net.roi_heads, name)
        n = ours.shape[0] if name.startswith("box") else net.roi_heads.grasp_coder.normalised_size
        ours[:n].copy_(getattr(model.roi_heads, name)[:n])
    net.eval()
    program = torch.jit.load(str(export_oognet(net, tmp_path / "m.ts", example_size=(H, W))))
    c, d = detector_inputs(*frame(0))
    with torch.no_grad():
        (a,), (b,) = net([c], [d]), program([c], [d])
    assert a["boxes"].shape[0] > 0
    for key in a:
        torch.testing.assert_close(b[key], a[key], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize(("kind", "fast", "atol"), [
    ("checkpoint", True, 1e-3),    # the fast inference copy: float rounding differs
    ("checkpoint", False, 1e-4), ("program", True, 1e-4)])
def test_loader_returns_the_documented_fields_equal_to_the_eager_model(kind, fast, atol,
                                                                       model, files):
    detector = load_grasp_detector(files[kind], fast=fast)
    if kind == "checkpoint":  # the fast copy has its batch norms folded away
        assert fast != any(isinstance(m, BATCH_NORMS) for m in detector.predict.modules())
    assert isinstance(detector, GraspDetector) and detector.class_names == NAMES
    rgb, depth = frame(0)
    objects = detector(rgb, depth)
    ref = eager_detections(model, rgb, depth)
    assert len(objects) == ref["boxes"].shape[0] > 0
    assert [f.name for f in dataclasses.fields(ObjectGrasp)] == [
        "class_name", "label", "score", "box", "grasp"]
    for obj, box, label, score, grasp in zip(objects, ref["boxes"], ref["labels"],
                                             ref["scores"], ref["grasps"], strict=True):
        assert obj.class_name == NAMES[obj.label - 1] and obj.label == int(label)
        assert isinstance(obj.score, float) and obj.score == pytest.approx(float(score), abs=1e-5)
        assert len(obj.box) == 4 and len(obj.grasp) == 5
        np.testing.assert_allclose(obj.box, box.numpy(), atol=atol)
        np.testing.assert_allclose(obj.grasp, grasp.numpy(), atol=atol)
        x1, y1, x2, y2 = obj.box
        assert 0 <= x1 <= x2 <= W and 0 <= y1 <= y2 <= H  # input pixels, not network pixels
        assert -math.pi / 2 <= obj.grasp[4] < math.pi / 2
    assert [o.score for o in objects] == sorted((o.score for o in objects), reverse=True)
    best = objects[0].score
    assert all(o.score >= best for o in load_grasp_detector(files[kind], min_score=best)(
        rgb, depth))


def test_loader_runs_a_checkpoint_in_bfloat16_and_refuses_it_elsewhere(files):
    detector = load_grasp_detector(files["checkpoint"], precision="bfloat16")
    assert any(isinstance(m, LowPrecision) for m in detector.predict.modules())
    rgb, depth = frame(0)
    assert all(isinstance(o.score, float) and len(o.grasp) == 5 for o in detector(rgb, depth))
    for path, fast in ((files["program"], True), (files["checkpoint"], False)):
        with pytest.raises(ValueError, match="precision='bfloat16', engine='torch' need a"):
            load_grasp_detector(path, fast=fast, precision="bfloat16")
        with pytest.raises(ValueError, match="engine='onnxruntime' need a checkpoint"):
            load_grasp_detector(path, fast=fast, engine="onnxruntime")
    with pytest.raises(ValueError, match="runs on the CPU"):
        load_grasp_detector(files["checkpoint"], device="cuda", engine="onnxruntime")


def test_loader_runs_a_checkpoint_on_onnxruntime_as_on_torch(files):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    detector = load_grasp_detector(files["checkpoint"], engine="onnxruntime")
    assert any(isinstance(m, OnnxRuntimePart) for m in detector.predict.modules())
    rgb, depth = frame(0)
    got, ref = detector(rgb, depth), load_grasp_detector(files["checkpoint"])(rgb, depth)
    assert len(got) == len(ref) > 0
    for g, r in zip(got, ref, strict=True):
        assert g.label == r.label and g.score == pytest.approx(r.score, abs=1e-4)
        np.testing.assert_allclose(g.grasp, r.grasp, rtol=1e-4, atol=1e-2)


def test_files_carry_class_names_normalisation_and_run_config(model, files):
    payload = read_checkpoint(files["checkpoint"])
    assert payload["format"] == CHECKPOINT_FORMAT and payload["class_names"] == NAMES
    assert payload["run_config"]["experiment_name"] == "oognet_cpu"
    assert payload["normalisation"]["grasp_std"] == pytest.approx(
        model.roi_heads.grasp_std.tolist())
    assert len(payload["normalisation"]["image_mean"]) == 6  # RGB and depth streams
    program_meta = load_grasp_detector(files["program"]).metadata
    assert program_meta["class_names"] == NAMES and program_meta["example_size"] == [H, W]
    assert program_meta["normalisation"] == payload["normalisation"]
    assert "depth_to_3channel" in program_meta["input"]["depth"]


def test_preprocessing_is_the_datasets(tmp_path):
    rgb, depth = frame(3)
    with DatasetWriter(tmp_path / "ds", NAMES) as w:
        w.add_image(rgb, depth)
    sample = GraspDataset(tmp_path / "ds")[0]
    c, d = detector_inputs(rgb, depth)
    assert np.isnan(depth).any()
    assert torch.equal(c, sample["rgb"]) and torch.equal(d, sample["depth3"])


def test_bad_inputs_name_the_expected_arrays(files):
    detector = load_grasp_detector(files["checkpoint"])
    rgb, depth = frame(0)
    with pytest.raises(ValueError, match=r"rgb must be an \(H, W, 3\) uint8"):
        detector(rgb.astype(np.float32), depth)
    with pytest.raises(ValueError, match="depth_m must be a float"):
        detector(rgb, depth[:, :10])


def test_old_checkpoint_format_still_loads(model, tmp_path):
    old = tmp_path / "old.pt"
    torch.save({"format": "oognet-checkpoint/1", "config": model.config,
                "state_dict": model.state_dict()}, old)
    assert load_oognet(old).config == model.config
    assert load_grasp_detector(old).class_names == NAMES


def test_wrong_or_corrupt_files_fail_clearly(files, tmp_path):
    with pytest.raises(FileNotFoundError, match="no such model file"):
        load_grasp_detector(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a model" * 100)
    with pytest.raises(ValueError, match=r"junk\.pt.*not a PyTorch zip archive"):
        load_grasp_detector(junk)
    for kind in ("checkpoint", "program"):
        truncated = tmp_path / f"truncated_{kind}.pt"
        truncated.write_bytes(files[kind].read_bytes()[:5000])
        with pytest.raises(ValueError, match="truncated"):
            load_grasp_detector(truncated)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(ValueError, match=r"not an OOGNet checkpoint \(format None"):
        load_grasp_detector(other)
    newer = tmp_path / "newer.pt"
    torch.save({"format": "oognet-checkpoint/9"}, newer)
    with pytest.raises(ValueError, match="oognet-checkpoint/9"):
        load_oognet(newer)
    no_names = tmp_path / "no_names.pt"
    unnamed = oognet(2, backbone="resnet18", pretrained=False, **SMALL)
    save_oognet(unnamed, no_names)
    with pytest.raises(ValueError, match="no class names"):
        load_grasp_detector(no_names)
    with pytest.raises(TypeError, match="must be an OOGNet"):
        export_oognet(torch.nn.Linear(2, 2), tmp_path / "x.ts")


def test_failed_writes_leave_no_file_and_keep_the_old_one(model, tmp_path, monkeypatch):
    def broken_save(obj, f, *args, **kwargs):
        Path(f).write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_oognet(model, tmp_path / "new.pt")
    monkeypatch.setattr(torch.jit, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        export_oognet(model, tmp_path / "new.ts", example_size=(H, W))
    assert list(tmp_path.iterdir()) == []  # neither the final name nor a temporary file
    (tmp_path / "kept.pt").write_bytes(b"previous")
    with pytest.raises(OSError, match="disk full"):
        save_oognet(model, tmp_path / "kept.pt")
    assert (tmp_path / "kept.pt").read_bytes() == b"previous"


def test_export_leaves_the_model_as_it_was(model, tmp_path):
    before = {k: v.clone() for k, v in model.state_dict().items()}
    decoder = model.roi_heads.grasp_decoder
    model.train()
    try:
        export_oognet(model, tmp_path / "m.ts", example_size=(H, W))
        assert model.training and model.roi_heads.grasp_decoder is decoder
    finally:
        model.eval()
    after = model.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)
    with pytest.raises(RuntimeError, match="eval mode"):
        model.train().detect([torch.zeros(6, H, W)])
    model.eval()
