"""OOGNet's grasp branch on the true boxes (oognet.model.grasp_probe): the loss split by grasp
part, known answers of the mean predictors on scenes built for them, and a trained branch that
beats them. ResNet-18 profile at 64 px on 96 x 144 px scenes (so the transform resizes)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from oognet.model import fit_target_stats, oognet
from oognet.model.grasp_probe import (
    NO_GRASP,
    OUTCOMES,
    PREDICTORS,
    ProbeScore,
    ambiguous_target_shares,
    ambiguous_targets,
    class_mean_codes,
    grasp_outcomes,
    per_class_rows,
    probe_rows,
    probe_true_boxes,
    score_codes,
    true_boxes,
)
from oognet.model.loss import GRASP_LOSS_PARTS, grasp_loss, grasp_loss_parts

H, W = 96, 144  # resized by exactly 2/3 to the 64 px input: angles keep their values
STEPS, LR = 40, 1e-3  # Adam on the grasp term, in the learning test
THETA = {1: 0.0, 2: 1.4}  # radians per class; the circular mean of the two is 0.7 (40° off each)


@pytest.fixture(autouse=True)
def seeded() -> None:
    torch.manual_seed(0)


def square_scene(side: int, corner: tuple[int, int], label: int) -> dict:
    """One square object per image, its single grasp at the box centre, 0.8 of the side wide
    and 0.25 high, turned by its class's angle: every object of a class has the same
    box-relative grasp code."""
    x1, y1 = corner
    rgb = torch.full((3, H, W), 40, dtype=torch.uint8)
    rgb[:, y1:y1 + side, x1:x1 + side] = torch.tensor([200, 40 * label, 30])[:, None, None]
    depth = torch.full((3, H, W), 200, dtype=torch.uint8)
    depth[:, y1:y1 + side, x1:x1 + side] = 90
    c = (x1 + side / 2, y1 + side / 2)
    return {"rgb": rgb, "depth3": depth, "target": {
        "boxes": torch.tensor([[x1, y1, x1 + side, y1 + side]], dtype=torch.float32),
        "labels": torch.tensor([label]),
        "grasps": torch.tensor([[c[0], c[1], 0.8 * side, 0.25 * side, THETA[label]]]),
        "grasp_object": torch.tensor([0])}}


def scenes() -> list[dict]:
    """Two objects of each class, different sizes and places."""
    return [square_scene(30, (10, 20), 1), square_scene(44, (60, 30), 1),
            square_scene(36, (70, 8), 2), square_scene(26, (20, 50), 2)]


def small_model(**kwargs: object):
    options = {"rois_per_image": 32, "rpn_post_nms_top_n": (100, 50), **kwargs}
    return oognet(2, backbone="resnet18", pretrained=False, min_size=64, max_size=96, **options)


def fitted_model_and_frames():
    """An untrained model in eval mode with the scenes' target statistics, and their frames."""
    model = small_model()
    model.set_target_stats(fit_target_stats([s["target"] for s in scenes()],
                                            model.roi_heads.grasp_coder))
    model.eval()
    return model, [true_boxes(model, s)[0] for s in scenes()]


def test_loss_parts_split_the_grasp_loss_by_parameter():
    target = torch.zeros(1, 5)
    pred = torch.tensor([[0.5, 0.0, 0.0, 2.0, math.pi + 0.2]])
    parts = grasp_loss_parts(pred, target, angle_period=math.pi)
    expected = torch.tensor([[0.125, 0.0, 0.0, 1.5, 0.02]])  # smooth L1; θ + π costs nothing
    assert torch.allclose(parts, expected, atol=1e-6)
    assert len(GRASP_LOSS_PARTS) == parts.shape[1] == 5
    assert torch.allclose(parts.sum(dim=1), grasp_loss(pred, target, angle_period=math.pi))
    cos_sin = grasp_loss_parts(torch.tensor([[0, 0, 0, 0, 0.4, -0.6]]), torch.zeros(1, 6))
    assert cos_sin.shape == (1, 5) and cos_sin[0, 4].item() == pytest.approx(0.08 + 0.18)
    binned = torch.zeros(1, 16)  # 6 bins: the target's bin is 0 (one-hot score)
    binned[0, 10] = 1.0
    assert grasp_loss_parts(binned, binned, angle_bins=6)[0, 4] > 0  # cross-entropy of scores
    assert torch.allclose(grasp_loss_parts(binned, binned, angle_bins=6).sum(dim=1),
                          grasp_loss(binned, binned, angle_bins=6))


def test_true_boxes_resize_the_objects_and_code_their_targets():
    model = small_model().eval()
    frame, image = true_boxes(model, square_scene(30, (10, 20), 1))
    scale = 64 / H
    assert frame.original_size == (H, W) and frame.input_size == (64, round(W * scale))
    assert image.shape[:2] == (1, 6) and image.shape[2] >= 64
    assert torch.allclose(frame.rois, torch.tensor([[10, 20, 40, 50]]) * scale, atol=0.5)
    assert torch.equal(frame.boxes, torch.tensor([[10.0, 20.0, 40.0, 50.0]]))
    assert frame.candidates.shape == (1, 1, 5) and frame.mask.tolist() == [[True]]
    assert torch.allclose(frame.candidates[:, 0], frame.nearest)
    no_grasps = square_scene(30, (10, 20), 1)
    no_grasps["target"].update(grasps=torch.zeros(0, 5), grasp_object=torch.zeros(0).long())
    assert true_boxes(model, no_grasps)[0].rois.shape == (0, 4)  # nothing to score


def test_the_true_target_scores_every_grasp_correct_at_zero_loss():
    model = small_model().eval()
    frames = [true_boxes(model, s)[0] for s in scenes()]
    score = score_codes(model, frames, [f.nearest for f in frames])
    assert score.n_objects == 4 and score.success == 1.0
    assert np.allclose(score.loss_parts, 0.0, atol=1e-6)
    assert np.allclose(score.loss_best, 0.0, atol=1e-6)
    assert np.allclose(score.angle_errors_deg, 0.0, atol=1e-3)


def test_class_mean_is_exact_where_a_class_has_one_grasp_and_the_pooled_mean_turns_wrong():
    """Every object of a class has the same box-relative grasp, so its class mean is exact;
    pooled over the two classes θ's circular mean is 0.7 rad, 40° from both: the right place and
    size with the wrong orientation ("angle"), and no loss but the angle term's."""
    model, frames = fitted_model_and_frames()
    overall, per_class = class_mean_codes(model, frames, 2)
    std, mean = model.roi_heads.grasp_std[4], model.roi_heads.grasp_mean[4]
    assert float(overall[4] * std + mean) == pytest.approx(0.7, abs=1e-5)
    exact = score_codes(model, frames, [per_class[f.labels - 1] for f in frames])
    assert exact.success == 1.0 and np.allclose(exact.loss_parts, 0.0, atol=1e-5)
    pooled = score_codes(model, frames, [overall.expand_as(f.nearest) for f in frames])
    assert pooled.outcomes["angle"] == 4 and pooled.success == 0.0
    assert np.allclose(pooled.angle_errors_deg, math.degrees(0.7), atol=0.05)
    assert np.allclose(pooled.loss_parts[:, :4], 0.0, atol=1e-5)
    assert (pooled.loss_parts[:, 4] > 0).all()


def test_per_class_rows_tell_the_classes_a_predictor_grasps_apart():
    """Exact codes for class 1's objects and the pooled mean (40° off) for class 2's: all of
    class 1 and none of class 2 correct; a class without test objects is left out."""
    model, frames = fitted_model_and_frames()
    overall, _ = class_mean_codes(model, frames, 2)
    mixed = score_codes(model, frames, [f.nearest if int(f.labels[0]) == 1
                                        else overall.expand_as(f.nearest) for f in frames])
    exact = score_codes(model, frames, [f.nearest for f in frames])
    rows = per_class_rows({"mixed": mixed, "exact": exact}, ["cube", "mug", "duck"])
    assert [(r["class"], r["predictor"]) for r in rows] == [
        ("cube", "mixed"), ("cube", "exact"), ("mug", "mixed"), ("mug", "exact")]
    assert [r["objects"] for r in rows] == [2, 2, 2, 2]
    assert [r["correct_pct"] for r in rows] == [100.0, 100.0, 0.0, 100.0]
    assert rows[2]["angle_pct"] == 100.0 and rows[2]["loss_angle"] > 0
    assert rows[0]["loss_nearest"] == pytest.approx(0.0, abs=1e-5)


def test_outcomes_count_a_missing_grasp_and_rows_give_shares():
    rect = np.array([[50.0, 50.0, 20.0, 20.0, 0.0]])  # turned 1 rad, still overlaps
    outcome, errors = grasp_outcomes([rect[0], None, rect[0] + [0, 0, 0, 0, 1.0]], [rect] * 3)
    assert outcome.tolist() == ["correct", NO_GRASP, "angle"]
    assert errors[[0, 2]] == pytest.approx([0.0, math.degrees(1.0)]) and math.isnan(errors[1])
    score = ProbeScore(outcome, np.array([1, 1, 2]), errors)
    assert score.outcomes == {"correct": 1, "angle": 1, "overlap": 0, "both": 0, NO_GRASP: 1}
    assert list(score.outcomes) == list(OUTCOMES)
    assert score.angle_errors_deg == pytest.approx([0.0, math.degrees(1.0)])
    assert score.of_class(1).outcome.tolist() == ["correct", NO_GRASP]
    model = small_model().eval()
    frames = [true_boxes(model, s)[0] for s in scenes()]
    rows = probe_rows({"exact": score_codes(model, frames, [f.nearest for f in frames])})
    assert rows[0]["correct_pct"] == 100.0 and rows[0]["no_grasp_pct"] == 0.0
    assert rows[0]["loss_nearest"] == pytest.approx(0.0, abs=1e-6)


def test_ambiguous_targets_flag_a_turned_rectangle_almost_as_near_the_centre():
    """Box (0, 0)-(40, 20): centre (20, 10), shorter side 20, so "almost as near" is 2 px
    further than the nearest rectangle. Object 0: a rectangle 90° turned 1 px further
    (ambiguous); object 1: one 90° turned 5 px further and one 20° turned at the centre (not:
    too far, and under 30°); object 2: no rectangles (left out); object 3: a lone rectangle."""
    boxes = torch.tensor([[0.0, 0, 40, 20], [0, 0, 40, 20], [50, 50, 60, 60], [0, 0, 40, 20]])
    grasps = torch.tensor([[20.0, 10, 8, 4, 0.0], [21, 10, 8, 4, math.pi / 2],
                           [20, 10, 8, 4, 0.1], [25, 10, 8, 4, 0.1 + math.pi / 2],
                           [20, 10, 8, 4, 0.1 + math.radians(20)], [19, 9, 8, 4, 1.0]])
    sample = {"target": {"boxes": boxes, "labels": torch.tensor([1, 1, 2, 3]), "grasps": grasps,
                         "grasp_object": torch.tensor([0, 0, 1, 1, 1, 3])}}
    labels, flags = ambiguous_targets(sample)
    assert labels.tolist() == [1, 1, 3] and flags.tolist() == [True, False, False]
    assert ambiguous_targets(sample, margin=0.3)[1].tolist() == [True, True, False]
    shares = ambiguous_target_shares([sample, sample], 4)
    assert shares[[0, 2]] == pytest.approx([50.0, 0.0])
    assert math.isnan(shares[1]) and math.isnan(shares[3])


def test_a_trained_grasp_branch_beats_the_mean_predictors_on_its_scenes():
    """Fitted to the four scenes by the model's own grasp loss, OOGNet's grasps on their true
    boxes cost under a quarter of the training mean's (whose cost is all orientation, 40° off),
    where the untrained branch, its codes near 0 (the mean), costs about as much; every object
    is scored once per predictor.

    Only the grasp branch learns, and it is fitted as the probe evaluates it: batch norm frozen
    and dropout off (with batch statistics over 4 images or a few ROIs and dropout on 4 ROIs, 40
    steps are chaotic: a 1e-6 change of the weights or another thread count can carry the result
    past the mean's), and the RPN keeps one proposal, so the foreground ROIs it is fitted on are
    the true boxes the probe scores. At torch seeds 0-9, with and without such a change of
    the weights, and on 1 or 2 threads, it ends under 1% of the training mean's cost."""
    model = small_model(norm="frozen_bn", rpn_post_nms_top_n=(1, 50))
    data = scenes()
    model.set_target_stats(fit_target_stats([s["target"] for s in data],
                                            model.roi_heads.grasp_coder))
    untrained = probe_rows(probe_true_boxes(model, data, data, 2))[0]["loss_nearest"]
    model.train()
    model.requires_grad_(False)
    branch = model.roi_heads.grasp_head.requires_grad_(True).eval()  # dropout off
    optimiser = torch.optim.Adam(branch.parameters(), lr=LR)
    rgb, depth = [s["rgb"] for s in data], [s["depth3"] for s in data]
    for _ in range(STEPS):
        loss = model(rgb, depth, [s["target"] for s in data])["loss_grasp"]
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    rows = {r["predictor"]: r for r in probe_rows(probe_true_boxes(model, data, data, 2))}
    assert list(rows) == list(PREDICTORS) and not model.training
    assert all(r["objects"] == 4 for r in rows.values())
    mean = rows["training mean"]["loss_nearest"]
    assert untrained > 0.75 * mean  # the bar below is out of an untrained branch's reach
    assert rows["OOGNet"]["loss_nearest"] < 0.25 * mean
    assert rows["OOGNet"]["correct_pct"] == 100.0 == rows["class mean"]["correct_pct"]
