"""Rectangle metric (eq. 4.18) and mAPg (4.7.3) against hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oognet.metrics.mapg import (
    GroundTruth,
    Predictions,
    average_precision,
    evaluate,
    mapg,
    top1_angle_errors_deg,
    top1_grasp_outcomes,
)
from oognet.metrics.rectangle import (
    angle_difference_rad,
    corners_to_grasps,
    grasp_corners,
    grasp_outcome,
    is_grasp_correct,
    jaccard_matrix,
    overlap_angle_error_rad,
)

D = math.radians


def j(a: list[float], b: list[float]) -> float:
    return float(jaccard_matrix(np.array([a]), np.array([b]))[0, 0])


def test_identical_rectangles_have_jaccard_one():
    g = [100.0, 80.0, 40.0, 12.0, D(17)]
    assert j(g, g) == pytest.approx(1.0, abs=1e-12)
    assert is_grasp_correct(np.array(g), np.array([g]))


def test_square_rotated_45_degrees_gives_regular_octagon():
    # side 2 square and its 45° turn meet in a regular octagon of inradius 1: area 8(√2−1);
    # union 8 − 8(√2−1), so J = (√2−1)/(2−√2) = 1/√2.
    assert j([0, 0, 2, 2, 0], [0, 0, 2, 2, D(45)]) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_rotation_by_29_is_correct_and_by_31_is_not():
    gt = np.array([[50.0, 50.0, 30.0, 30.0, 0.0]])
    assert is_grasp_correct(np.array([50.0, 50.0, 30.0, 30.0, D(29)]), gt)
    assert not is_grasp_correct(np.array([50.0, 50.0, 30.0, 30.0, D(31)]), gt)
    # the 31° square still overlaps a lot: only the angle fails it
    assert j([50, 50, 30, 30, D(31)], gt[0].tolist()) > 0.6


def test_plus_89_and_minus_89_degrees_differ_by_2():
    assert float(angle_difference_rad(D(89), D(-89))) == pytest.approx(D(2))
    a, b = [0, 0, 40, 10, D(89)], [0, 0, 40, 10, D(-89)]
    assert is_grasp_correct(np.array(a), np.array([b]))
    assert j(a, b) > 0.75


def test_half_overlapping_rectangles():
    # 20 x 10 boxes shifted by 10 px: intersection 100, union 300 -> J = 1/3, correct.
    assert j([0, 0, 20, 10, 0], [10, 0, 20, 10, 0]) == pytest.approx(1 / 3)
    assert is_grasp_correct(np.array([10.0, 0, 20, 10, 0]), np.array([[0.0, 0, 20, 10, 0]]))
    # shifted by 12 px: intersection 80, union 320 -> J = 0.25 exactly, not "above 0.25".
    assert j([0, 0, 20, 10, 0], [12, 0, 20, 10, 0]) == 0.25
    assert not is_grasp_correct(np.array([12.0, 0, 20, 10, 0]), np.array([[0.0, 0, 20, 10, 0]]))


def test_vertical_grasps():
    v = [30.0, 30.0, 40.0, 10.0, D(90)]
    corners = grasp_corners(np.array(v))[0]
    np.testing.assert_allclose(corners[:, 0].min(), 25.0, atol=1e-9)  # h spans x
    np.testing.assert_allclose(corners[:, 1].min(), 10.0, atol=1e-9)  # w spans y
    assert is_grasp_correct(np.array([30.0, 30.0, 40.0, 10.0, D(-90)]), np.array([v]))
    # same polygon as a horizontal 10 x 40 grasp, but the gripper would close across the other
    # axis: J = 1, orientation off by 90°, so wrong.
    h = [30.0, 30.0, 10.0, 40.0, 0.0]
    assert j(v, h) == pytest.approx(1.0)
    assert not is_grasp_correct(np.array(h), np.array([v]))


@pytest.mark.parametrize("bad", [[0, 0, 0, 10, 0], [0, 0, 10, -1, 0], [0, 0, 10, 10, np.nan]])
def test_degenerate_rectangle_raises(bad):
    with pytest.raises(ValueError):
        jaccard_matrix(np.array([bad], dtype=float), np.array([[0.0, 0, 10, 10, 0]]))


def test_corners_round_trip():
    g = np.array([[12.0, 34.0, 25.0, 8.0, D(-40)], [1.0, 2.0, 3.0, 4.0, D(80)]])
    np.testing.assert_allclose(corners_to_grasps(grasp_corners(g)), g, atol=1e-9)


def test_average_precision_all_point():
    # TP, FP, TP with 2 ground truths: envelope 1 up to recall .5, 2/3 up to 1 -> AP 5/6.
    assert average_precision(np.array([1, 0, 1], bool), 2) == pytest.approx(5 / 6)
    assert average_precision(np.array([], bool), 3) == 0.0


def _hand_built():
    good = [50, 50, 40, 10, 0]
    g_a = GroundTruth(boxes=np.array([[0, 0, 100, 100], [200, 200, 300, 300]], float),
                      labels=np.array([1, 2]),
                      grasps=[np.array([good], float), np.array([[250, 250, 40, 10, 0]], float)])
    g_b = GroundTruth(boxes=np.array([[0, 0, 100, 100]], float), labels=np.array([1]),
                      grasps=[np.array([good], float)])
    p_a = Predictions(boxes=np.array([[0, 0, 100, 100], [0, 0, 100, 100], [200, 200, 300, 300]],
                                     float),
                      labels=np.array([1, 1, 2]), scores=np.array([0.9, 0.8, 0.7]),
                      grasps=np.array([good, good, [250, 250, 40, 10, D(45)]], float))
    p_b = Predictions(boxes=np.array([[0, 0, 100, 100]], float), labels=np.array([1]),
                      scores=np.array([0.75]), grasps=np.array([good], float))
    return [g_a, g_b], [p_a, p_b]


def test_mapg_on_hand_built_predictions():
    # class 1, by score: .9 TP (image A), .8 FP (duplicate of the matched object), .75 TP (B):
    #   precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1 -> AP = 1/2 * 1 + 1/2 * 2/3 = 5/6.
    # class 2: the one detection has the right box but its grasp is 45° off -> FP, AP = 0.
    # mAPg = (5/6 + 0) / 2 = 5/12.
    gts, preds = _hand_built()
    m, ap = mapg(gts, preds)
    assert ap == pytest.approx({1: 5 / 6, 2: 0.0})
    assert m == pytest.approx(5 / 12)
    ev = evaluate(gts, preds)
    # top-1 grasp per object: A/1 ok, A/2 wrong grasp, B/1 ok -> 2/3
    assert ev.top1_grasp_success == pytest.approx(2 / 3)
    # pycocotools, boxes exact so every IoU threshold agrees; 101-point interpolation:
    # class 1 -> (51 * 1 + 50 * 2/3) / 101, class 2 -> 1 (detection ignores grasps).
    ap1 = (51 + 50 * 2 / 3) / 101
    assert ev.detection_ap50 == pytest.approx((ap1 + 1) / 2, abs=1e-6)
    assert ev.detection_map == pytest.approx((ap1 + 1) / 2, abs=1e-6)


def test_grasp_outcome_names_the_condition_that_fails():
    bar, square = [50.0, 50.0, 40.0, 10.0, 0.0], [150.0, 50.0, 20.0, 20.0, 0.0]
    gt = np.array([bar, square])
    assert grasp_outcome(np.array(bar), gt) == "correct"
    # the square turned a quarter: the same polygon (J = 1), 90° off -> angle
    assert grasp_outcome(np.array([150.0, 50.0, 20.0, 20.0, D(90)]), gt) == "angle"
    # the bar turned 45° in place: J = 100/sin45 / (800 - 100/sin45) = 0.215, 45° off -> both
    assert grasp_outcome(np.array([50.0, 50.0, 40.0, 10.0, D(45)]), gt) == "both"
    # aligned with both but overlapping neither -> overlap
    assert grasp_outcome(np.array([100.0, 150.0, 40.0, 10.0, D(10)]), gt) == "overlap"
    assert grasp_outcome(np.array(bar), np.zeros((0, 5))) == "both"


def test_overlap_angle_error_on_hand_computed_cases():
    bar, square = [50.0, 50.0, 40.0, 10.0, 0.0], [150.0, 50.0, 20.0, 20.0, 0.0]
    gt = np.array([bar, square])
    turned = [50.0, 50.0, 40.0, 10.0, D(20)]
    assert j(turned, bar) > 0.25  # overlaps the bar, 20° off it
    assert overlap_angle_error_rad(np.array(turned), gt) == pytest.approx(D(20))
    # the square a quarter turn on (the same polygon): 90° from the only rectangle it overlaps
    quarter = np.array([150.0, 50.0, 20.0, 20.0, D(90)])
    assert overlap_angle_error_rad(quarter, gt) == pytest.approx(D(90))
    # of two rectangles it overlaps, the nearer in angle counts; θ compared modulo π
    crossed = np.array([square, [150.0, 50.0, 20.0, 20.0, D(170)]])
    assert overlap_angle_error_rad(np.array([150.0, 50.0, 20.0, 20.0, D(-5)]),
                                   crossed) == pytest.approx(D(5))
    # overlapping nothing (45°-turned bar: J = 0.215), and no rectangles at all
    assert math.isnan(overlap_angle_error_rad(np.array([50.0, 50.0, 40.0, 10.0, D(45)]), gt))
    assert math.isnan(overlap_angle_error_rad(np.array(bar), np.zeros((0, 5))))


def test_overlap_angle_error_splits_correct_from_angle_off():
    rng = np.random.default_rng(3)
    gt = np.column_stack([rng.uniform(40, 60, 4), rng.uniform(40, 60, 4),
                          rng.uniform(20, 40, 4), rng.uniform(8, 15, 4),
                          rng.uniform(-np.pi / 2, np.pi / 2, 4)])
    seen = set()
    for _ in range(300):
        pred = np.array([*rng.uniform(35, 65, 2), rng.uniform(20, 40), rng.uniform(8, 15),
                         rng.uniform(-np.pi, np.pi)])
        outcome, err = grasp_outcome(pred, gt), overlap_angle_error_rad(pred, gt)
        seen.add(outcome)
        if outcome in ("correct", "angle"):
            assert (err < D(30)) == (outcome == "correct") and 0.0 <= err <= np.pi / 2
        else:
            assert math.isnan(err)
    assert {"correct", "angle"} <= seen and seen & {"overlap", "both"}


def test_top1_outcomes_count_every_object_once():
    gts, preds = _hand_built()
    # an object of class 3 that nothing detects
    g_b = gts[1]
    gts[1] = GroundTruth(boxes=np.vstack([g_b.boxes, [[300, 0, 340, 40]]]),
                         labels=np.array([1, 3]),
                         grasps=[*g_b.grasps, np.array([[320, 20, 20, 8, 0]], float)])
    # A/1 and B/1 correct; A/2's top-1 grasp is the bar turned 45° (J = 0.215) -> both
    assert top1_grasp_outcomes(gts, preds) == {"undetected": 1, "correct": 2, "angle": 0,
                                               "overlap": 0, "both": 1}
    ev = evaluate(gts, preds)
    assert ev.top1_outcomes["undetected"] == 1 and ev.top1_grasp_success == pytest.approx(2 / 4)
    # the two correct top-1 grasps lie exactly on their rectangles; A/2 overlaps none
    np.testing.assert_allclose(top1_angle_errors_deg(gts, preds), [0.0, 0.0], atol=1e-9)
    np.testing.assert_array_equal(ev.top1_angle_errors_deg, top1_angle_errors_deg(gts, preds))


def test_top1_angle_errors_take_the_top_scoring_detection():
    gts, preds = _hand_built()
    p_b = preds[1]
    # a higher-scoring detection of B's object whose grasp is the bar turned 20°
    preds[1] = Predictions(boxes=np.vstack([p_b.boxes, [[0, 0, 100, 100]]]),
                           labels=np.array([1, 1]), scores=np.array([0.75, 0.95]),
                           grasps=np.vstack([p_b.grasps, [[50, 50, 40, 10, D(20)]]]))
    errors = top1_angle_errors_deg(gts, preds)
    np.testing.assert_allclose(np.sort(errors), [0.0, 20.0], atol=1e-9)


def test_matching_takes_the_object_whose_grasp_fits():
    # Two overlapping objects of one class; the first detection's box is nearer object a
    # but its grasp fits only object b. Matching to b (not to the max-IoU a) leaves a free for
    # the second detection: both are TP, AP = 1. A max-IoU-first rule would make the first an
    # FP (precision 0, 1/2 at recall 0, 1/2) and give AP 1/4.
    ga, gb = [30, 50, 40, 10, 0], [80, 50, 40, 10, D(90)]
    gt = GroundTruth(boxes=np.array([[0, 0, 100, 100], [10, 0, 110, 100]], float),
                     labels=np.array([3, 3]), grasps=[np.array([ga], float),
                                                      np.array([gb], float)])
    pr = Predictions(boxes=np.array([[2, 0, 102, 100], [0, 0, 100, 100]], float),
                     labels=np.array([3, 3]), scores=np.array([0.9, 0.8]),
                     grasps=np.array([gb, ga], float))
    m, ap = mapg([gt], [pr])
    assert ap[3] == pytest.approx(1.0)
    assert m == pytest.approx(1.0)


def test_wrong_class_is_never_a_hit():
    gts, preds = _hand_built()
    wrong = [Predictions(p.boxes, np.full_like(p.labels, 7), p.scores, p.grasps) for p in preds]
    m, ap = mapg(gts, wrong)
    assert m == 0.0 and set(ap) == {1, 2}
