"""OOGNet's loss (eqs. 4.8-4.11), grasp coding and target choice, on hand-made tensors.

Shapes: R ROIs, F grasp-branch ROIs, K classes, D grasp code size.
"""

from __future__ import annotations

import math

import pytest
import torch

from oognet.model.loss import (
    cell_grasp_loss,
    grasp_loss,
    oognet_roi_loss,
    periodic_difference,
    smooth_l1,
)
from oognet.model.postprocess import (
    best_cell_codes,
    cell_grasp_codes,
    resize_grasps,
    select_class_grasps,
)
from oognet.model.targets import (
    LOG_SIZE_CLIP,
    GraspCoder,
    angle_bin_centres,
    best_grasp_codes,
    cell_grasp_targets,
    fit_target_stats,
    nearest_grasps,
    wrap_angle,
)


def test_smooth_l1_matches_eq_4_10():
    x = torch.tensor([-2.0, -0.5, 0.0, 1.0, 3.0])
    assert torch.allclose(smooth_l1(x), torch.tensor([1.5, 0.125, 0.0, 0.5, 2.5]))


def _golden_inputs() -> dict[str, torch.Tensor]:
    """R = 3 ROIs (labels 1, background, 2), K = 2, D = 5; every non-zero entry hand-placed."""
    box_regression = torch.zeros(3, 12)
    box_regression[0, 4:8] = torch.tensor([0.5, -2.0, 0.0, 0.0])  # ROI 0, class 1
    box_regression[1, :] = 5.0  # background ROI: must be ignored
    box_regression[2, 8:12] = torch.tensor([0.0, 0.0, 1.0, 0.0])  # ROI 2, class 2
    grasp_regression = torch.zeros(3, 10)
    grasp_regression[0, 0:5] = torch.tensor([0.2, 0.0, 0.0, 0.0, 0.0])  # ROI 0, class 1
    grasp_regression[1, :] = 7.0  # background ROI: must be ignored
    # ROI 2, class 2: x off by 3, θ off by one period (2π in units with std_θ = 0.5) + 0.3
    grasp_regression[2, 5:10] = torch.tensor([3.0, 0.0, 0.0, 0.0, 2 * math.pi + 0.3])
    return {"class_logits": torch.zeros(3, 3), "box_regression": box_regression,
            "grasp_regression": grasp_regression, "labels": torch.tensor([1, 0, 2]),
            "box_targets": torch.zeros(3, 4), "grasp_targets": torch.zeros(3, 5),
            "grasp_rois": torch.tensor([0, 1, 2])}


def test_joint_loss_golden_values():
    losses = oognet_roi_loss(**_golden_inputs(), angle_period=2 * math.pi)
    assert losses["loss_classifier"].item() == pytest.approx(math.log(3), abs=1e-6)
    # (0.125 + 1.5) + 0.5, over R = 3
    assert losses["loss_box_reg"].item() == pytest.approx(2.125 / 3, abs=1e-6)
    # 0.02 + (2.5 + 0.5 · 0.3²), over R = 3
    assert losses["loss_grasp"].item() == pytest.approx(2.565 / 3, abs=1e-6)


def test_class_agnostic_grasp_output_gives_the_same_loss():
    """One grasp block for every class (``grasp_output="agnostic"``): each ROI's row is the
    block its class took in the golden case, so every term is the same."""
    inputs = _golden_inputs()
    g = inputs["grasp_regression"]
    inputs["grasp_regression"] = torch.stack([g[0, 0:5], g[1, 0:5], g[2, 5:10]])
    agnostic = oognet_roi_loss(**inputs, angle_period=2 * math.pi)
    golden = oognet_roi_loss(**_golden_inputs(), angle_period=2 * math.pi)
    assert all(torch.equal(agnostic[k], golden[k]) for k in golden)


def test_loss_weights_scale_their_terms_only():
    base = oognet_roi_loss(**_golden_inputs(), angle_period=2 * math.pi)
    weighted = oognet_roi_loss(**_golden_inputs(), angle_period=2 * math.pi,
                               box_weight=2.0, grasp_weight=0.5)
    assert weighted["loss_classifier"] == base["loss_classifier"]
    assert weighted["loss_box_reg"].item() == pytest.approx(2 * base["loss_box_reg"].item())
    assert weighted["loss_grasp"].item() == pytest.approx(0.5 * base["loss_grasp"].item())


def test_all_background_gives_zero_box_and_grasp_loss_and_gradient():
    inputs = _golden_inputs()
    inputs["labels"] = torch.zeros(3, dtype=torch.int64)
    inputs["box_regression"].requires_grad_(True)
    inputs["grasp_regression"].requires_grad_(True)
    losses = oognet_roi_loss(**inputs, angle_period=math.pi)
    assert losses["loss_box_reg"].item() == 0.0
    assert losses["loss_grasp"].item() == 0.0
    (losses["loss_box_reg"] + losses["loss_grasp"]).backward()
    assert not inputs["box_regression"].grad.any()
    assert not inputs["grasp_regression"].grad.any()


def test_loss_without_grasp_rois():
    inputs = _golden_inputs()
    inputs.update(grasp_regression=torch.zeros(0, 10), grasp_targets=torch.zeros(0, 5),
                  grasp_rois=torch.zeros(0, dtype=torch.int64))
    losses = oognet_roi_loss(**inputs, angle_period=math.pi)
    assert losses["loss_grasp"].item() == 0.0
    assert losses["loss_box_reg"].item() == pytest.approx(2.125 / 3, abs=1e-6)


def test_periodic_difference_and_grasp_loss_ignore_half_turns():
    d = torch.tensor([0.0, math.pi, -math.pi, 2 * math.pi + 0.25, math.pi / 2 + 0.1])
    assert torch.allclose(periodic_difference(d, math.pi),
                          torch.tensor([0.0, 0.0, 0.0, 0.25, -math.pi / 2 + 0.1]), atol=1e-6)
    target = torch.tensor([[0.1, -0.2, 0.3, 0.0, 0.4]])
    flipped = target + torch.tensor([[0.0, 0.0, 0.0, 0.0, math.pi]])
    assert grasp_loss(flipped, target, angle_period=math.pi).item() == pytest.approx(0, abs=1e-6)
    assert grasp_loss(flipped, target).item() > 1.0  # without the period it would cost


@pytest.mark.parametrize("encoding", ["angle", "cos_sin", "bins"])
def test_coder_round_trip_and_half_turn_symmetry(encoding: str):
    coder = GraspCoder(encoding)
    rois = torch.tensor([[10.0, 20.0, 50.0, 40.0], [0.0, 0.0, 30.0, 90.0]])
    grasps = torch.tensor([[30.0, 25.0, 18.0, 6.0, 0.7], [12.0, 50.0, 10.0, 4.0, -1.2]])
    codes = coder.encode(grasps, rois)
    assert codes.shape == (2, coder.code_size)
    assert torch.allclose(coder.decode(codes, rois), grasps, atol=1e-5)
    turned = grasps + torch.tensor([0.0, 0.0, 0.0, 0.0, math.pi])
    assert torch.allclose(coder.encode(turned, rois), codes, atol=1e-5)
    loss = grasp_loss(coder.encode(turned, rois), codes, coder.angle_period, coder.angle_bins)
    assert torch.allclose(loss, grasp_loss(codes, codes, coder.angle_period, coder.angle_bins))
    if not coder.angle_bins:  # the bins loss holds a cross-entropy, which never reaches 0
        assert torch.allclose(loss, torch.zeros(2), atol=1e-6)


@pytest.mark.parametrize("encoding", ["angle", "cos_sin", "bins"])
def test_extreme_size_codes_decode_to_finite_positive_rectangles(encoding: str):
    # A diverging or untrained network can output any size code; exp() must neither overflow
    # nor underflow to a zero side, which the rectangle metric rejects.
    coder = GraspCoder(encoding)
    rois = torch.tensor([[10.0, 20.0, 50.0, 60.0]]).repeat(3, 1)  # s = 40 px
    codes = torch.zeros(3, coder.code_size)
    codes[:, 2:4] = torch.tensor([[-500.0, -500.0], [500.0, 500.0], [-1.0, 2.0]])
    sides = coder.decode(codes, rois)[:, 2:4]
    assert torch.isfinite(sides).all() and (sides > 0).all()
    bound = math.exp(LOG_SIZE_CLIP)
    assert torch.allclose(sides[0], torch.full((2,), 40.0 / bound))
    assert torch.allclose(sides[1], torch.full((2,), 40.0 * bound))
    assert torch.allclose(sides[2], torch.tensor([40.0 * math.exp(-1.0), 40.0 * math.exp(2.0)]))


def test_bins_code_by_hand():
    """6 bins of 30° centred at ±15°, ±45°, ±75°: θ = 0.7 rad (40.1°) is in bin 4 (45°)."""
    coder = GraspCoder("bins", angle_bins=6)
    assert coder.code_size == 16 and coder.normalised_size == 4 and coder.angle_period is None
    assert torch.allclose(torch.rad2deg(angle_bin_centres(6)),
                          torch.tensor([-75.0, -45.0, -15.0, 15.0, 45.0, 75.0]))
    roi = torch.tensor([[0.0, 0.0, 20.0, 20.0]])
    code = coder.encode(torch.tensor([[10.0, 10.0, 20.0, 20.0, 0.7]]), roi)[0]
    width = math.pi / 6
    assert torch.allclose(code[:4], torch.zeros(4), atol=1e-6)  # centred, w = h = sqrt(area)
    assert code[10:].tolist() == [0, 0, 0, 0, 1, 0]
    assert code[4 + 4].item() == pytest.approx((0.7 - math.pi / 4) / width, abs=1e-6)
    assert code[4 + 0].item() == pytest.approx((0.7 - math.pi + 5 * math.pi / 12) / width,
                                               abs=1e-5)  # 40.1° is -139.9° from -75°: wrapped
    # Either side of ±90°: bins 0 and 5, and both decode to the same rectangle modulo π.
    rois = roi.repeat(2, 1)
    edge = coder.encode(torch.tensor([[10.0, 10.0, 9.0, 3.0, -math.pi / 2],
                                      [10.0, 10.0, 9.0, 3.0, math.pi / 2 - 1e-4]]), rois)
    assert edge[:, 10:].argmax(dim=1).tolist() == [0, 5]
    back = coder.decode(edge, rois)[:, 4]
    assert abs(periodic_difference(back[0] - back[1], math.pi).item()) == pytest.approx(1e-4,
                                                                                      abs=1e-5)
    # Decoding takes the best-scored bin and its own offset, whatever the other bins hold.
    pred = torch.zeros(1, 16)
    pred[0, 4:10] = torch.tensor([0.4, 0.25, -0.3, 0.1, 0.2, 0.0])
    pred[0, 10:] = torch.tensor([0.0, 3.0, 1.0, 0.0, 0.0, 2.0])
    theta = coder.decode(pred, roi)[0, 4].item()
    assert theta == pytest.approx(-math.pi / 2 + 1.75 * width, abs=1e-6)
    with pytest.raises(ValueError, match="angle_bins"):
        GraspCoder("bins", angle_bins=1)


def test_bins_loss_is_cross_entropy_plus_the_target_bins_offset():
    target = torch.zeros(1, 16)
    target[0, 4:10] = torch.tensor([0.9, 0.5, 0.3, -0.2, 0.1, -0.4])
    target[0, 13] = 1.0  # bin 3
    pred = torch.zeros(1, 16)
    pred[0, 0] = 0.5  # a position code 0.5 off: smooth L1 0.125
    pred[0, 4 + 3] = 0.2  # the target bin's offset 0.4 off: 0.08
    pred[0, 4:7] = torch.tensor([5.0, -5.0, 5.0])  # other bins' offsets do not count
    expected = 0.125 + math.log(6) + 0.08  # equal scores: cross-entropy log 6
    assert grasp_loss(pred, target, angle_bins=6).item() == pytest.approx(expected, abs=1e-5)
    pred[0, 10 + 3] = 30.0  # all the score on the target bin: no cross-entropy left
    assert grasp_loss(pred, target, angle_bins=6).item() == pytest.approx(0.205, abs=1e-5)
    pred[0, 10 + 3], pred[0, 10 + 0] = 0.0, 30.0  # all on bin 0: cross-entropy 30
    assert grasp_loss(pred, target, angle_bins=6).item() == pytest.approx(30.205, abs=1e-4)
    with pytest.raises(ValueError, match="16 columns"):
        grasp_loss(pred[:, :15], target[:, :15], angle_bins=6)
    # The best target of two candidates is the one whose bin the prediction scores highest.
    other = target.clone()
    other[0, 10:] = 0.0
    other[0, 10] = 1.0
    chosen = best_grasp_codes(pred, torch.stack([target, other], dim=1),
                              torch.ones(1, 2, dtype=torch.bool), angle_bins=6)
    assert torch.equal(chosen, other)


def test_coder_rejects_unknown_encoding():
    with pytest.raises(ValueError, match="angle_encoding must be one of"):
        GraspCoder("degrees")


def test_wrap_angle_range():
    t = torch.tensor([-math.pi / 2, math.pi / 2, math.pi, 3.0])
    w = wrap_angle(t)
    assert ((w >= -math.pi / 2) & (w < math.pi / 2)).all()
    assert torch.allclose(w, torch.tensor([-math.pi / 2, -math.pi / 2, 0.0, 3.0 - math.pi]),
                          atol=1e-6)


def test_nearest_grasp_of_the_matched_object_is_the_target():
    rois = torch.tensor([[0.0, 0.0, 20.0, 20.0], [0.0, 0.0, 20.0, 20.0], [50.0, 50.0, 60.0, 60.0]])
    objects = torch.tensor([0, 1, 2])
    grasps = torch.tensor([[2.0, 2.0, 5.0, 2.0, 0.0],  # object 0, far from ROI centre (10, 10)
                           [11.0, 9.0, 5.0, 2.0, 0.5],  # object 0, nearest
                           [10.0, 10.0, 5.0, 2.0, 1.0],  # object 1 (other object for ROI 0)
                           [30.0, 30.0, 5.0, 2.0, 1.5]])  # object 1
    grasp_object = torch.tensor([0, 0, 1, 1])
    target, valid = nearest_grasps(rois, objects, grasps, grasp_object)
    assert valid.tolist() == [True, True, False]  # object 2 has no grasp
    assert torch.equal(target[0], grasps[1])
    assert torch.equal(target[1], grasps[2])


def test_best_grasp_is_the_candidate_of_least_grasp_loss():
    pred = torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.1],
                         [1.0, 1.0, 0.0, 0.0, 2.9]])
    candidates = torch.tensor([
        [[0.2, 0.0, 0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 0.0, 0.1], [3.0, 0.0, 0.0, 0.0, 0.1]],
        # ROI 1: candidate 0 equals the prediction but is masked out (another object's
        # rectangle); candidate 1 is 1.5 off in angle (cost 1.0), candidate 2 3.0 off (2.5).
        [[1.0, 1.0, 0.0, 0.0, 2.9], [1.0, 1.0, 0.0, 0.0, 1.4], [1.0, 1.0, 0.0, 0.0, -0.1]]])
    mask = torch.tensor([[True, True, True], [False, True, True]])
    assert torch.equal(best_grasp_codes(pred, candidates, mask), candidates[[0, 1], [1, 1]])
    # With the angle code periodic in 3.0 units, -0.1 is 2.9 - 3.0: no angle difference at all.
    assert torch.equal(best_grasp_codes(pred, candidates, mask, angle_period=3.0),
                       candidates[[0, 1], [1, 2]])
    assert best_grasp_codes(pred[:0], candidates[:0], mask[:0]).shape == (0, 5)
    with pytest.raises(ValueError, match="at least one candidate"):
        best_grasp_codes(pred, candidates, torch.tensor([[True, False, False], [False] * 3]))


def test_fit_target_stats_shapes_and_determinism():
    t = {"boxes": torch.tensor([[10.0, 10.0, 50.0, 40.0], [60.0, 5.0, 90.0, 70.0]]),
         "grasps": torch.tensor([[30.0, 25.0, 20.0, 6.0, 0.3], [20.0, 20.0, 10.0, 5.0, -0.8],
                                 [75.0, 40.0, 15.0, 6.0, 1.4]]),
         "grasp_object": torch.tensor([0, 0, 1])}
    coder = GraspCoder("cos_sin")
    a = fit_target_stats([t], coder, seed=3)
    b = fit_target_stats([t], coder, seed=3)
    assert a.box_mean.shape == (4,) and a.grasp_std.shape == (6,)
    assert (a.box_std > 0).all() and (a.grasp_std > 0).all()
    assert torch.equal(a.grasp_mean, b.grasp_mean) and torch.equal(a.box_std, b.box_std)
    empty = {**t, "grasps": torch.zeros(0, 5), "grasp_object": torch.zeros(0, dtype=torch.int64)}
    with pytest.raises(ValueError, match="at least one object with grasps"):
        fit_target_stats([empty], coder)
    # The bins code normalises its 4 position codes only, with the same statistics.
    bins = fit_target_stats([t], GraspCoder("bins"), seed=3)
    assert bins.grasp_mean.shape == (16,)
    assert torch.allclose(bins.grasp_mean[:4], a.grasp_mean[:4])
    assert torch.allclose(bins.grasp_std[:4], a.grasp_std[:4])
    assert torch.equal(bins.grasp_mean[4:], torch.zeros(12))
    assert torch.equal(bins.grasp_std[4:], torch.ones(12))


def test_select_class_grasps_takes_the_predicted_class_block():
    reg = torch.arange(2 * 3 * 5, dtype=torch.float32).reshape(2, 15)  # K = 3, D = 5
    out = select_class_grasps(reg, torch.tensor([3, 1]), 5)
    assert torch.equal(out[0], reg[0, 10:15]) and torch.equal(out[1], reg[1, 0:5])
    with pytest.raises(ValueError, match="object classes 1..3"):
        select_class_grasps(reg, torch.tensor([0, 1]), 5)
    agnostic = reg[:, :5]  # one class-agnostic block serves every class
    assert torch.equal(select_class_grasps(agnostic, torch.tensor([3, 1]), 5), agnostic)


def test_resize_grasps():
    g = torch.tensor([[10.0, 20.0, 8.0, 4.0, 0.4], [5.0, 5.0, 6.0, 2.0, 0.0]])
    twice = resize_grasps(g, (50, 60), (100, 120))
    assert torch.allclose(twice, g * torch.tensor([2.0, 2.0, 2.0, 2.0, 1.0]), atol=1e-5)
    squeezed = resize_grasps(g[1:], (50, 60), (25, 120))  # θ = 0: w along x, h along y
    assert torch.allclose(squeezed, torch.tensor([[10.0, 2.5, 12.0, 1.0, 0.0]]), atol=1e-6)


def test_cell_targets_take_each_rectangle_inside_the_roi_by_its_cell():
    """A 70×70 ROI on a 7×7 grid has 10-px cells. Object 0's rectangles at (15, 15) and (18, 12)
    share cell (1, 1) and the one nearer its centre (15, 15) wins; (65, 35) is cell (3, 6); a
    rectangle of object 1 and one outside the ROI are nobody's target."""
    rois = torch.tensor([[0.0, 0.0, 70.0, 70.0]])
    grasps = torch.tensor([[18.0, 12.0, 5, 2, 0], [15.0, 15.0, 5, 2, 0], [65.0, 35.0, 5, 2, 0],
                           [45.0, 45.0, 5, 2, 0], [80.0, 10.0, 5, 2, 0]])
    index, positive = cell_grasp_targets(rois, torch.tensor([0]), grasps,
                                         torch.tensor([0, 0, 0, 1, 0]), 7)
    assert index.shape == positive.shape == (1, 49)
    assert torch.nonzero(positive[0]).squeeze(1).tolist() == [1 * 7 + 1, 3 * 7 + 6]
    assert index[0, 8].item() == 1 and index[0, 27].item() == 2
    none, empty = cell_grasp_targets(rois, torch.tensor([0]), torch.zeros(0, 5),
                                     torch.zeros(0, dtype=torch.int64), 7)
    assert not empty.any() and none.shape == (1, 49)


def test_cell_codes_add_each_cell_centre_to_its_prediction():
    """A zero map predicts every grasp at its cell's centre: cell (i, j) of S = 2 lies ±¼ ROI
    sizes from the ROI centre, i.e. ±¼ / std in normalised units; other codes pass through."""
    maps = torch.zeros(1, 6, 2, 2)
    maps[0, 0, 1, 0] = 3.0  # quality of row 1, column 0
    maps[0, 5] = 0.7  # the angle code
    quality, codes = cell_grasp_codes(maps, torch.tensor([0.5, 0.25]))
    assert quality.tolist() == [[0.0, 0.0, 3.0, 0.0]]
    expected_x = torch.tensor([-0.25, 0.25, -0.25, 0.25]) / 0.5
    expected_y = torch.tensor([-0.25, -0.25, 0.25, 0.25]) / 0.25
    assert torch.allclose(codes[0, :, 0], expected_x) and torch.allclose(codes[0, :, 1], expected_y)
    assert torch.allclose(codes[0, :, 4], torch.full((4,), 0.7))
    assert torch.equal(best_cell_codes(quality, codes), codes[:, 2])


def test_cell_grasp_loss_golden_values():
    """Two cells, one positive: eq. 4.9 on its code (x off by 2: 1.5) plus the qualities'
    cross-entropy, positives and negatives averaged apart (logits 0: log 2 each)."""
    quality = torch.zeros(1, 2)
    codes = torch.zeros(1, 2, 5)
    codes[0, 0, 0] = 2.0
    positive = torch.tensor([[True, False]])
    loss = cell_grasp_loss(quality, codes, torch.zeros(1, 5), positive, angle_period=math.pi)
    assert loss.item() == pytest.approx(1.5 + 2 * math.log(2), abs=1e-6)
    sure = cell_grasp_loss(torch.tensor([[20.0, -20.0]]), codes, codes[0, :1], positive,
                           angle_period=math.pi)
    assert sure.item() == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="positive cell"):
        cell_grasp_loss(quality, codes, torch.zeros(0, 5), torch.zeros(1, 2, dtype=torch.bool))
