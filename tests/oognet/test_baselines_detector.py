"""Faster R-CNN baseline (torchvision parts) and the object-grasp association of 4.7.3."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torchvision
from torchvision.models.detection import FasterRCNN, fasterrcnn_resnet50_fpn
from torchvision.ops import FrozenBatchNorm2d

from oognet.baselines.association import GRASP_SCORE_THRESHOLD, associate
from oognet.baselines.detector import (
    detect,
    detector_losses,
    faster_rcnn,
    train_detector,
)

H, W = 64, 96
SMALL = {"min_size": 64, "max_size": 96}



def _samples(n: int = 2) -> list[dict]:
    """RGB samples with one red (class 1) and one blue (class 2) box each."""
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        rgb = np.full((3, H, W), 120, np.uint8)
        x1, y1 = int(rng.integers(2, 20)), int(rng.integers(2, 30))
        rgb[:, y1:y1 + 24, x1:x1 + 30] = np.array([220, 40, 40])[:, None, None]
        rgb[:, 30:56, 60:90] = np.array([40, 60, 220])[:, None, None]
        out.append({"rgb": torch.from_numpy(rgb), "image_id": len(out) + 1,
                    "target": {"boxes": torch.tensor([[x1, y1, x1 + 30, y1 + 24],
                                                      [60, 30, 90, 56]], dtype=torch.float32),
                               "labels": torch.tensor([1, 2])}})
    return out


def test_builds_both_profiles():
    small = faster_rcnn(2, "resnet18", pretrained=False, **SMALL)
    assert isinstance(small, FasterRCNN)
    assert small.roi_heads.box_predictor.cls_score.out_features == 3   # + background
    assert small.transform.min_size == (64,) and small.config["backbone"] == "resnet18"
    # the thesis-size profile is torchvision's fasterrcnn_resnet50_fpn, parameter for parameter
    big = faster_rcnn(2, "resnet50", pretrained=False)
    reference = fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=3)
    assert (sum(p.numel() for p in big.parameters())
            == sum(p.numel() for p in reference.parameters()))
    with pytest.raises(ValueError, match="backbone must be one of"):
        faster_rcnn(2, "vgg16", pretrained=False)
    with pytest.raises(ValueError, match="unknown detector options"):
        faster_rcnn(2, "resnet18", pretrained=False, anchors=3)
    with pytest.raises(TypeError, match="pretrained must be a bool"):
        faster_rcnn(2, "resnet18", pretrained="yes")


def test_training_steps_lower_the_loss_on_a_fixed_batch():
    """Eight SGD steps (momentum 0.9) on one batch end well under 0.7 of the first loss (0.2 to
    0.33 of it at torch seeds 0-9). After the first step's drop the loss sits near 0.6 of the
    first for about three steps while the momentum turns, so fewer steps decide nothing."""
    torch.manual_seed(0)
    model = faster_rcnn(2, "resnet18", pretrained=False, **SMALL)
    batch = _samples(2)
    model.train()
    optimizer = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9)

    def step() -> float:
        torch.manual_seed(1)   # the same RPN / ROI sampling each time
        loss = sum(detector_losses(model, batch).values())
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        return float(loss.detach())

    losses = [step() for _ in range(8)]
    assert set(detector_losses(model, batch)) == {"loss_classifier", "loss_box_reg",
                                                  "loss_objectness", "loss_rpn_box_reg"}
    assert losses[-1] < 0.7 * losses[0], losses


def test_train_detector_and_detect():
    torch.manual_seed(0)
    model = faster_rcnn(2, "resnet18", pretrained=False, **SMALL)
    history = train_detector(model, _samples(2), epochs=2, lr=0.01, batch_size=2, seed=0,
                             warmup_steps=1, progress=False)
    assert len(history) == 2 and history[1] < history[0] and not model.training
    (det,) = detect(model, _samples(1))
    assert set(det) == {"boxes", "labels", "scores"}
    assert det["boxes"].shape[1:] == (4,) and len(det["labels"]) == len(det["scores"])
    assert det["labels"].numel() == 0 or set(det["labels"].tolist()) <= {1, 2}
    adamw = train_detector(model, _samples(2), epochs=1, lr=1e-3, batch_size=2, seed=0,
                           optimizer="adamw", lr_step_steps=1, progress=False)
    assert len(adamw) == 1 and np.isfinite(adamw[0])
    with pytest.raises(ValueError, match="optimizer must be one of"):
        train_detector(model, _samples(2), 1, 1e-3, 2, 0, optimizer="adam", progress=False)


def test_missing_weights_file_names_the_path_and_the_opt_out(tmp_path):
    missing = tmp_path / "resnet18-f37072fd.pth"
    with pytest.raises(FileNotFoundError, match=r"resnet18-f37072fd\.pth.*pretrained=False"):
        faster_rcnn(2, "resnet18", weights_path=missing, pretrained=True)
    with pytest.raises(FileNotFoundError, match="no weights_path given"):
        faster_rcnn(2, "resnet18", pretrained=True)


def test_local_backbone_weights_are_loaded_and_frozen(tmp_path):
    torch.manual_seed(3)
    state = torchvision.models.resnet18().state_dict()
    path = tmp_path / "resnet18.pth"
    torch.save(state, path)
    model = faster_rcnn(2, "resnet18", weights_path=path, pretrained=True, **SMALL)
    body = model.backbone.body
    torch.testing.assert_close(body.conv1.weight, state["conv1.weight"])
    torch.testing.assert_close(body.layer4[1].bn2.running_var, state["layer4.1.bn2.running_var"])
    assert isinstance(body.bn1, FrozenBatchNorm2d)
    assert not body.conv1.weight.requires_grad and body.layer4[0].conv1.weight.requires_grad
    bad = tmp_path / "other.pth"
    torch.save({"conv1.weight": torch.zeros(1)}, bad)
    with pytest.raises(ValueError, match=r"other\.pth is not a torchvision resnet18"):
        faster_rcnn(2, "resnet18", weights_path=bad, pretrained=True)


# -- association (4.7.3) ------------------------------------------------------------------


def _boxes() -> dict:
    """Two detections: centres (10, 10) and (50, 20)."""
    return {"boxes": np.array([[0, 0, 20, 20], [40, 10, 60, 30]], float),
            "labels": np.array([3, 5]), "scores": np.array([0.9, 0.6])}


def test_each_object_takes_the_nearest_grasp_above_the_threshold():
    grasps = np.array([[12, 10, 8, 4, 0.1],     # 2 px from object 1
                       [50, 21, 8, 4, 0.2],     # 1 px from object 2
                       [10, 10, 8, 4, 0.3],     # on object 1's centre, but score 0.2
                       [49, 20, 8, 4, 0.4]])    # 1 px from object 2, later: loses the tie
    p = associate(**_boxes(), grasps=grasps, grasp_scores=np.array([0.5, 0.3, 0.2, 0.9]))
    np.testing.assert_array_equal(p.grasps, grasps[[0, 1]])
    np.testing.assert_array_equal(p.labels, [3, 5])
    np.testing.assert_array_equal(p.scores, [0.9, 0.6])   # the detector's scores
    np.testing.assert_array_equal(p.boxes, _boxes()["boxes"])


def test_threshold_is_strict_and_grasps_may_be_shared():
    assert GRASP_SCORE_THRESHOLD == 0.25
    grasps = np.array([[10, 10, 8, 4, 0.0], [30, 15, 8, 4, 0.5]])
    # exactly 0.25 does not pass ("higher than 0.25"); both objects take the one remaining
    p = associate(**_boxes(), grasps=grasps, grasp_scores=np.array([0.25, 0.26]))
    np.testing.assert_array_equal(p.grasps, grasps[[1, 1]])


def test_objects_without_a_grasp_are_left_out():
    grasps = np.array([[10, 10, 8, 4, 0.0]])
    p = associate(**_boxes(), grasps=grasps, grasp_scores=np.array([0.1]))
    assert p.boxes.shape == (0, 4) and p.grasps.shape == (0, 5) and len(p.labels) == 0
    p = associate(**_boxes(), grasps=np.zeros((0, 5)), grasp_scores=np.zeros(0))
    assert len(p.scores) == 0
    none = associate(np.zeros((0, 4)), np.zeros(0), np.zeros(0), grasps, np.array([0.9]))
    assert none.grasps.shape == (0, 5)
    tensors = associate(*(torch.as_tensor(v) for v in _boxes().values()),
                        torch.as_tensor(grasps), torch.tensor([0.9]))
    np.testing.assert_array_equal(tensors.grasps, grasps[[0, 0]])
    with pytest.raises(ValueError, match="grasp scores"):
        associate(**_boxes(), grasps=grasps, grasp_scores=np.zeros(2))
