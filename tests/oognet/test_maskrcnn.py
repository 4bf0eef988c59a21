"""Mask R-CNN object detection and centroids (thesis 4.3.2, eq. 4.3): centroids of hand-made
masks, the model, its part sizes and its local weights, one training step, the metrics, the
detector file, and ``train.py experiment=maskrcnn_cpu`` end to end on a toy dataset written
here (with tiny overrides of the profile).

Shapes: R objects, H x W the image; toy scenes of 64 x 80 px.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torchvision.models import resnet18
from torchvision.models.detection import maskrcnn_resnet50_fpn

from bcirun.config import compose_run_config
from oognet.data.dataset import GraspDataset
from oognet.data.format import DatasetWriter
from oognet.detection import (
    DetectedObject,
    load_maskrcnn,
    load_object_detector,
    maskrcnn,
    object_centroids,
    save_maskrcnn,
)
from oognet.detection.instances import Instances, ground_truth_instances
from oognet.detection.metrics import centroid_error, coco_instance_map
from oognet.detection.model import CLASS_SPECIFIC
from oognet.metrics.mapg import GroundTruth, Predictions, coco_detection_map
from oognet.training.maskrcnn import (
    MaskRCNNModule,
    build_model,
    run_maskrcnn_experiment,
    split_batch,
)

ROOT = Path(__file__).resolve().parents[2]
H, W = 64, 80
NAMES = ["red_box", "blue_box"]
SMALL = {"min_size": 64, "max_size": 96}



def write_toy_dataset(root: Path, n_images: int = 8, seed: int = 0) -> Path:
    """Scenes of a red and/or a blue rectangle on a grey table (one grasp each)."""
    rng = np.random.default_rng(seed)
    colours = {1: (220, 40, 40), 2: (40, 60, 220)}
    with DatasetWriter(root, NAMES) as w:
        for _ in range(n_images):
            rgb = np.full((H, W, 3), 120, np.uint8)
            objects = []
            for label in rng.permutation([1, 2])[:rng.integers(1, 3)]:
                bw, bh = int(rng.integers(14, 24)), int(rng.integers(10, 16))
                x1 = int(rng.integers(2, W // 2 - bw)) + (W // 2 if label == 2 else 0)
                y1 = int(rng.integers(2, H - bh - 2))
                mask = np.zeros((H, W), bool)
                mask[y1:y1 + bh, x1:x1 + bw] = True
                rgb[mask] = colours[int(label)]
                objects.append((int(label), mask, np.array(
                    [[x1 + bw / 2, y1 + bh / 2, bh + 4.0, 4.0, np.pi / 2]])))
            image_id = w.add_image(rgb, np.full((H, W), 0.9, np.float32))
            for label, mask, grasps in objects:
                w.add_object(image_id, label, mask, grasps)
    return root


@pytest.fixture(scope="module")
def toy_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_toy_dataset(tmp_path_factory.mktemp("maskrcnn") / "boxes")


def small_model(**kwargs: object) -> torch.nn.Module:
    torch.manual_seed(0)
    return maskrcnn(2, backbone="resnet18", pretrained=False, class_names=NAMES,
                    **{**SMALL, **kwargs})


def test_centroids_of_hand_made_masks_are_exact():
    masks = np.zeros((3, 6, 8), bool)
    masks[0, 2:5, 3:6] = True                  # 3 x 3 square centred on (x, y) = (4, 3)
    masks[1, 0:4, 1] = True                    # L: a column at x = 1, y = 0..3
    masks[1, 3, 2:5] = True                    #    and a foot at y = 3, x = 2..4
    centroids = object_centroids(masks)        # mask 2 is empty
    np.testing.assert_array_equal(centroids[0], [4.0, 3.0])
    np.testing.assert_allclose(centroids[1], [(4 * 1 + 2 + 3 + 4) / 7, (0 + 1 + 2 + 3 * 4) / 7],
                               rtol=0, atol=1e-12)
    assert np.isnan(centroids[2]).all() and centroids.shape == (3, 2)
    assert object_centroids(np.zeros((0, 6, 8), bool)).shape == (0, 2)
    with pytest.raises(ValueError, match="bool"):
        object_centroids(masks.astype(np.float32))


def test_resnet50_model_has_torchvisions_layout_and_loads_coco_weights(tmp_path):
    coco = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=91)
    path = tmp_path / "maskrcnn_coco.pth"
    torch.save(coco.state_dict(), path)
    model = maskrcnn(2, backbone="resnet50", weights="coco", weights_path=path)
    ours, theirs = model.state_dict(), coco.state_dict()
    assert set(ours) == {k for k in theirs if not k.endswith("num_batches_tracked")}
    differ = {k for k in ours if ours[k].shape != theirs[k].shape}
    assert differ and all(k.startswith(CLASS_SPECIFIC) for k in differ)
    assert model.roi_heads.box_predictor.cls_score.out_features == 3   # K + background
    assert model.roi_heads.mask_predictor.mask_fcn_logits.out_channels == 3
    same = [k for k in ours if k not in differ and ours[k].dtype.is_floating_point]
    assert all(torch.equal(ours[k], theirs[k]) for k in same)
    assert model.config["norm"] == "frozen_bn" and model.config["trainable_layers"] == 3
    assert not model.backbone.body.conv1.weight.requires_grad  # stages 1-2 frozen
    with pytest.raises(ValueError, match=r"maskrcnn_coco\.pth.*not a torchvision Mask R-CNN"):
        torch.save(resnet18(weights=None).state_dict(), path)
        maskrcnn(2, backbone="resnet50", weights="coco", weights_path=path)


def test_imagenet_backbone_weights_go_into_the_resnet(tmp_path):
    net = resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(net.state_dict(), path)
    model = maskrcnn(2, backbone="resnet18", weights="imagenet", weights_path=path, **SMALL)
    assert torch.equal(model.backbone.body.layer4[1].conv2.weight, net.layer4[1].conv2.weight)
    random = small_model()
    assert random.config["norm"] == "bn" and random.config["trainable_layers"] == 5
    assert all(p.requires_grad for p in random.parameters())


def test_missing_or_wrong_weights_fail_clearly(tmp_path, toy_root):
    missing = tmp_path / "none.pth"
    with pytest.raises(FileNotFoundError, match="not found") as err:
        maskrcnn(2, weights_path=missing)
    assert str(missing) in str(err.value) and "pretrained=False" in str(err.value)
    with pytest.raises(FileNotFoundError, match="no weights_path"):
        maskrcnn(2)
    with pytest.raises(ValueError, match="pretrained=False"):
        maskrcnn(2, pretrained=False, weights_path=missing)
    with pytest.raises(ValueError, match="not available for backbone='resnet18'"):
        maskrcnn(2, backbone="resnet18", weights="coco", weights_path=missing)
    with pytest.raises(ValueError, match="backbone must be one of"):
        maskrcnn(2, backbone="vgg16", pretrained=False)
    cfg = compose_run_config(["experiment=maskrcnn", f"data.root={toy_root}",
                              f"model.weights_path={missing}"], tmp_path)
    with pytest.raises(FileNotFoundError, match=r"model\.weights_path=.*none\.pth.*"
                                                r"model\.pretrained=false"):
        run_maskrcnn_experiment(cfg, tmp_path / "run")


def cpu_model_config(tmp_path: Path, *overrides: str):
    """The ``model`` node of ``experiment=maskrcnn_cpu`` at the toy images' size."""
    return compose_run_config(["experiment=maskrcnn_cpu", "model.min_size=64",
                               "model.max_size=96", *overrides], tmp_path).model


def test_init_from_starts_from_a_saved_model_and_names_what_differs(tmp_path):
    torch.manual_seed(0)
    trained = build_model(cpu_model_config(tmp_path), NAMES)
    path = save_maskrcnn(trained.eval(), tmp_path / "maskrcnn.pt")
    torch.manual_seed(1)  # a fresh build would start elsewhere
    started = build_model(cpu_model_config(tmp_path, f"model.init_from={path}"), NAMES)
    saved, got = trained.state_dict(), started.state_dict()
    assert set(saved) == set(got) and all(torch.equal(saved[k], got[k]) for k in saved)
    torch.manual_seed(1)
    fresh = build_model(cpu_model_config(tmp_path), NAMES).state_dict()
    assert not all(torch.equal(saved[k], fresh[k]) for k in saved)

    with pytest.raises(FileNotFoundError, match=r"model\.init_from=.*missing\.pt"):
        build_model(cpu_model_config(tmp_path, f"model.init_from={tmp_path / 'missing.pt'}"),
                    NAMES)
    with pytest.raises(ValueError, match="trained on the classes"):
        build_model(cpu_model_config(tmp_path, f"model.init_from={path}"), NAMES[::-1])
    with pytest.raises(ValueError, match=r"model\.fpn_channels \(file 128, config 64\)"):
        build_model(cpu_model_config(tmp_path, f"model.init_from={path}",
                                     "model.fpn_channels=64"), NAMES)
    with pytest.raises(ValueError, match="model.pretrained=false"):
        build_model(cpu_model_config(tmp_path, f"model.init_from={path}",
                                     "model.pretrained=true"), NAMES)


def test_arm_view_profile_fine_tunes_the_cpu_model_and_reports_where_it_started(toy_root,
                                                                                 tmp_path):
    cfg = compose_run_config(["experiment=maskrcnn_cpu_arm_view"], tmp_path)
    assert str(cfg.model.init_from).endswith("outputs/maskrcnn_cpu/run/maskrcnn.pt")
    assert str(cfg.data.root).endswith("grasp_arm_view") and not cfg.model.pretrained
    torch.manual_seed(0)
    start = save_maskrcnn(build_model(cpu_model_config(tmp_path), NAMES).eval(),
                          tmp_path / "start.pt")
    cfg = compose_run_config(["experiment=maskrcnn_cpu_arm_view", f"data.root={toy_root}",
                              f"model.init_from={start}", "data.max_train_images=2",
                              "data.val_fraction=0.25", "model.epochs=1", "model.min_size=64",
                              "model.max_size=96", "num_threads=1"], tmp_path)
    result = run_maskrcnn_experiment(cfg, tmp_path / "run")
    row = result.row
    assert "| the starting model (model.init_from), same test images |" in result.table
    for key in ("box_map", "box_ap50", "mask_map", "mask_ap50", "centroid_recall"):
        assert 0.0 <= row[f"start_{key}"] <= 100.0 and 0.0 <= row[f"test_{key}"] <= 100.0
    assert "start_centroid_error_px" in row and row["n_test"] == 2


def test_one_training_step_lowers_the_loss_on_a_fixed_batch(toy_root, one_step):
    dataset = GraspDataset(toy_root)
    images, targets = split_batch([dataset[0], dataset[1]])
    model = small_model()
    module = MaskRCNNModule(model, {"name": "sgd", "lr": 2e-3, "momentum": 0.9,
                                    "weight_decay": 1e-4, "lr_step_iters": 10_000})
    optimizer = module.configure_optimizers()["optimizer"]
    model.train()

    def loss() -> torch.Tensor:
        torch.manual_seed(0)  # the same anchor and proposal samples each time
        losses = model(images, targets)
        assert set(losses) == {"loss_classifier", "loss_box_reg", "loss_mask",
                               "loss_objectness", "loss_rpn_box_reg"}
        return sum(losses.values())

    before, after = one_step(loss, optimizer)
    assert torch.isfinite(before) and after < before, (before.item(), after.item())


def test_metrics_on_perfect_and_shifted_predictions(toy_root):
    dataset = GraspDataset(toy_root)
    gts = [ground_truth_instances(dataset[i]) for i in range(len(dataset))]
    perfect = [dataclasses.replace(g, scores=np.ones(len(g.labels))) for g in gts]
    ev = coco_instance_map(gts, perfect)
    assert ev == {"box_map": 1.0, "box_ap50": 1.0, "mask_map": 1.0, "mask_ap50": 1.0}
    assert centroid_error(gts, perfect) == (0.0, 1.0)
    # one pixel to the right (the toy objects end at least one pixel before the border)
    shifted = [dataclasses.replace(p, masks=np.roll(p.masks, 1, axis=2),
                                   boxes=p.boxes + [1, 0, 1, 0]) for p in perfect]
    error, recall = centroid_error(gts, shifted)
    assert error == pytest.approx(1.0) and recall == 1.0
    ev = coco_instance_map(gts, shifted)
    assert 0 < ev["mask_map"] < 1 and ev["mask_ap50"] == 1.0
    # the box numbers are those of the grasp evaluator's plain detection mAP
    as_gt = [GroundTruth(g.boxes, g.labels, [], g.masks.shape[1:]) for g in gts]
    as_pred = [Predictions(p.boxes, p.labels, p.scores, np.zeros((len(p.labels), 5)))
               for p in shifted]
    assert (ev["box_map"], ev["box_ap50"]) == pytest.approx(coco_detection_map(as_gt, as_pred))
    empty = [Instances(np.zeros((0, 4)), np.zeros(0, int), np.zeros((0, H, W), bool),
                       np.zeros(0))] * len(gts)
    assert coco_instance_map(gts, empty)["mask_map"] == 0.0
    assert centroid_error(gts, empty)[1] == 0.0


def test_centroid_error_is_the_median_over_matched_objects():
    """Three 40 px squares, predicted 1, 1 and 10 px to the right: the median error is 1 px
    (a mean would be 4); a detection of the wrong class does not count."""
    h, w = 60, 200
    gt_masks = np.zeros((3, h, w), bool)
    for k in range(3):
        gt_masks[k, 10:50, 10 + 60 * k:50 + 60 * k] = True
    gt_boxes = np.array([[10 + 60 * k, 10, 50 + 60 * k, 50] for k in range(3)], float)
    shifts = [1, 1, 10]
    masks = np.stack([np.roll(m, d, axis=1) for m, d in zip(gt_masks, shifts, strict=True)])
    boxes = gt_boxes + np.array([[d, 0, d, 0] for d in shifts])
    gt = Instances(gt_boxes, np.array([1, 2, 1]), gt_masks)
    pred = Instances(boxes, np.array([1, 2, 1]), masks, np.ones(3))
    assert centroid_error([gt], [pred]) == (pytest.approx(1.0), 1.0)
    wrong = dataclasses.replace(pred, labels=np.array([1, 1, 1]))
    error, recall = centroid_error([gt], [wrong])
    assert error == pytest.approx(5.5) and recall == pytest.approx(2 / 3)


def test_part_sizes_are_built_saved_and_checked(tmp_path):
    model = small_model(fpn_channels=32, anchor_sizes=[8, 16, 32, 64, 128], box_head_size=64,
                        mask_head_channels=16, rpn_proposals_train=50, rpn_proposals_test=20,
                        roi_samples=32)
    assert model.backbone.out_channels == 32
    assert model.backbone.fpn.layer_blocks[0][0].out_channels == 32
    assert model.rpn.anchor_generator.sizes == ((8,), (16,), (32,), (64,), (128,))
    assert model.roi_heads.box_head.fc7.out_features == 64
    assert model.roi_heads.mask_head[0][0].out_channels == 16
    assert model.roi_heads.fg_bg_sampler.batch_size_per_image == 32
    assert model.rpn._post_nms_top_n == {"training": 50, "testing": 20}
    loaded = load_maskrcnn(save_maskrcnn(model.eval(), tmp_path / "slim.pt"))
    assert loaded.config == model.config
    assert all(torch.equal(a, b) for a, b in zip(loaded.state_dict().values(),
                                                 model.state_dict().values(), strict=True))
    with pytest.raises(ValueError, match="anchor_sizes must be 5"):
        small_model(anchor_sizes=[16, 32])
    with pytest.raises(ValueError, match="roi_samples"):
        small_model(roi_samples=0)


def test_detector_file_round_trip_fields_and_errors(tmp_path, monkeypatch):
    model = small_model().eval()
    path = save_maskrcnn(model, tmp_path / "m" / "maskrcnn.pt", run_config={"seed": 0})
    assert [p.name for p in path.parent.iterdir()] == ["maskrcnn.pt"]
    loaded = load_maskrcnn(path)
    rgb = np.full((H, W, 3), 120, np.uint8)
    rgb[20:40, 10:30] = (220, 40, 40)
    image = torch.from_numpy(rgb.transpose(2, 0, 1).copy()).float() / 255
    with torch.no_grad():
        ref = model([image])[0]
        torch.testing.assert_close(loaded([image])[0]["boxes"], ref["boxes"])
    objects = load_object_detector(path)(rgb)
    assert len(objects) == len(ref["boxes"])
    assert [f.name for f in dataclasses.fields(DetectedObject)] == [
        "class_name", "label", "score", "box", "mask", "centroid"]
    for obj in objects:
        assert obj.class_name == NAMES[obj.label - 1] and len(obj.box) == 4
        assert obj.mask.shape == (H, W) and obj.mask.dtype == bool
        if obj.mask.any():
            assert obj.centroid == tuple(object_centroids(obj.mask[None])[0])
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError, match=r"junk\.pt"):
        load_object_detector(junk)
    other = tmp_path / "other.pt"
    torch.save({"format": "oognet-checkpoint/2"}, other)
    with pytest.raises(ValueError, match="not a Mask R-CNN checkpoint"):
        load_maskrcnn(other)
    with pytest.raises(FileNotFoundError):
        load_object_detector(tmp_path / "missing.pt")

    def broken_save(obj, f, *args, **kwargs):
        Path(f).write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_maskrcnn(model, tmp_path / "new" / "maskrcnn.pt")
    assert list((tmp_path / "new").iterdir()) == []


@pytest.mark.slow
def test_train_py_maskrcnn_cpu_writes_every_output(toy_root, tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "experiment=maskrcnn_cpu",
         f"data.root={toy_root}", "data.max_train_images=2", "data.val_fraction=0.25",
         "model.epochs=1", "model.min_size=64", "model.max_size=96", "logger=csv",
         "num_threads=1", f"hydra.run.dir={out}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("config_resolved.yaml", "metrics.csv", "results.md", "maskrcnn.pt",
                 "checkpoints/best.ckpt"):
        assert (out / name).is_file(), name
    assert "| mask mAP (%) |" in proc.stdout and "4.7.4" in proc.stdout
    assert "runner: oognet.training.maskrcnn.run_maskrcnn_experiment" in (
        out / "config_resolved.yaml").read_text()
    with (out / "metrics.csv").open() as f:
        (row,) = list(csv.DictReader(f))
    assert row["experiment"] == "maskrcnn_cpu" and row["n_train"] == "2"
    assert row["n_test"] == "2"  # the 20 % test split of 8 images
    for key in ("test_box_map", "test_mask_map", "test_mask_ap50"):
        assert 0.0 <= float(row[key]) <= 100.0
    detector = load_object_detector(out / "maskrcnn.pt")
    assert detector.class_names == NAMES
    assert isinstance(detector(np.full((H, W, 3), 120, np.uint8)), list)
