"""Table 4.5's plumbing (system.grasping.table_4_5): the rows that run without checkpoints,
the skipped rows' reasons, the "10 of 25" draw, a one-trial table, and the generated layouts
(the target touches another object in the multi-object layout, scenes repeat by seed)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from system.grasping.scene import generated_scene
from system.grasping.table_4_5 import add_arguments, drawn, row_specs, table_4_5


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None)
    return add_arguments(parser).parse_args(list(argv))


def test_without_checkpoints_only_the_ground_truth_simulator_truth_row_runs():
    specs, skipped = row_specs(parse())
    assert [s.name for s in specs] == ["ground-truth rectangle / simulator-truth"]
    assert len(skipped) == 3
    assert any("--detector" in s for s in skipped) and any("--oognet" in s for s in skipped)
    assert any("--frcnn" in s and "--grconvnet" in s for s in skipped)


def test_given_paths_make_rows_whose_loading_names_a_missing_file(tmp_path):
    specs, skipped = row_specs(parse("--oognet", str(tmp_path / "oognet.pt"),
                                     "--detector", str(tmp_path / "maskrcnn.pt")))
    assert len(specs) == 4 and len(skipped) == 1  # 2 predictors x 2 perceptions
    oognet_row = next(s for s in specs if s.predictor == "OOGNet")
    with pytest.raises(FileNotFoundError, match="oognet.pt"):
        oognet_row.build()


def test_the_draw_is_ten_distinct_trials_fixed_by_the_seed():
    a = drawn(0, 25, 10, 3, 1)
    assert len(set(a.tolist())) == 10 and a.min() >= 0 and a.max() < 25
    np.testing.assert_array_equal(a, drawn(0, 25, 10, 3, 1))
    assert not np.array_equal(a, drawn(0, 25, 10, 4, 1))


def test_multi_object_layout_touches_the_target_and_repeats_by_seed():
    scene = generated_scene("multi-overlapping", "cube", seed=3, key=(3, 1, 0))
    try:
        others = [b for b in scene.objects if b != scene.target]
        assert 2 <= len(others) <= 4
        assert any(scene.table.in_contact(scene.target, b) for b in others)
        first = {b: scene.position_m(b) for b in scene.objects}
    finally:
        scene.close()
    again = generated_scene("multi-overlapping", "cube", seed=3, key=(3, 1, 0))
    try:
        for b, p in first.items():
            np.testing.assert_allclose(again.position_m(b), p, atol=1e-9)
    finally:
        again.close()


def test_one_trial_table_counts_the_trial(tmp_path):
    args = parse("--trials", "1", "--draw", "1", "--classes", "cube", "--layouts", "single")
    out = table_4_5(args)
    (row,) = out.tables["table_4_5.csv"]
    assert row["trials"] == 1
    failures = sum(v for k, v in row.items() if k.startswith("failed: "))
    assert row["execution_success"] + failures == 1
    assert row["execution_success_1_drawn"] == row["execution_success"]
    assert "simulator-truth" in row["row"]
    assert len(out.tables["table_4_5_thesis.csv"]) == 14
    assert "97.8%" in out.texts["table_4_5.md"]  # the thesis' total beside ours


def test_workers_give_the_same_table_and_perception_picks_the_rows(tmp_path):
    argv = ("--trials", "2", "--draw", "1", "--classes", "cube", "--layouts", "single")
    here = table_4_5(parse(*argv))
    spread = table_4_5(parse(*argv, "--workers", "2"))
    strip = [{k: v for k, v in r.items() if k != "mean_trial_s"}
             for r in here.tables["table_4_5.csv"]]
    assert strip == [{k: v for k, v in r.items() if k != "mean_trial_s"}
                     for r in spread.tables["table_4_5.csv"]]
    specs, skipped = row_specs(parse("--detector", str(tmp_path / "maskrcnn.pt"),
                                     "--perception", "detector"))
    assert [s.name for s in specs] == ["ground-truth rectangle / Mask R-CNN"]
    specs, skipped = row_specs(parse("--perception", "detector"))
    assert specs == [] and any("--detector" in s for s in skipped)
    specs, _ = row_specs(parse("--oognet", str(tmp_path / "oognet.pt"), "--predictors", "oognet"))
    assert [s.name for s in specs] == ["OOGNet / simulator-truth"]
    with pytest.raises(ValueError, match="--workers"):
        table_4_5(parse(*argv, "--workers", "0"))
