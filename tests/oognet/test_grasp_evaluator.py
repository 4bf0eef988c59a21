"""The evaluator command on a small dataset and predictions file."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from oognet.data.format import DatasetWriter, GraspDatasetError
from oognet.metrics.results_file import load_predictions

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "eval_grasps.py"


def _dataset(root: Path) -> Path:
    with DatasetWriter(root, ["cup", "pen"]) as w:
        for _ in range(2):
            i = w.add_image(np.zeros((40, 60, 3), np.uint8), np.ones((40, 60), np.float32))
            m = np.zeros((40, 60), bool)
            m[5:15, 5:25] = True
            w.add_object(i, 1, m, np.array([[15.0, 10.0, 14.0, 4.0, 0.0]]))
            m = np.zeros((40, 60), bool)
            m[20:30, 40:50] = True
            w.add_object(i, 2, m, np.array([[45.0, 25.0, 12.0, 4.0, np.pi / 2]]))
    return root


@pytest.mark.slow
def test_eval_command_prints_the_table(tmp_path):
    root = _dataset(tmp_path / "ds")
    coco = json.loads((root / "annotations.json").read_text())
    preds = [{"image_id": a["image_id"], "category_id": a["category_id"], "bbox": a["bbox"],
              "score": 0.9, "grasp": a["grasps"][0]} for a in coco["annotations"]]
    preds[1]["grasp"] = [45.0, 25.0, 12.0, 4.0, 0.0]  # image 1, pen: grasp 90° off -> wrong
    (tmp_path / "p.json").write_text(json.dumps(preds))
    out = subprocess.run([sys.executable, str(SCRIPT), "--dataset", str(root), "--predictions",
                          str(tmp_path / "p.json"), "--split", "all", "--figure",
                          str(tmp_path / "f.png"), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    # cup: 2/2 -> AP 100; pen: scores tie, image order: wrong (FP) then right (TP) ->
    # precision 0, 1/2 at recall 0, 1/2 -> AP 1/4; mAPg = (100 + 25) / 2 = 62.5
    assert any(ln.split() == ["cup", "2", "100.0"] for ln in lines)
    assert any(ln.split() == ["pen", "2", "25.0"] for ln in lines)
    assert any(ln.split() == ["mAPg", "62.5"] for ln in lines)
    assert any(ln.startswith("top-1 grasp success") and "75.0" in ln for ln in lines)
    outcomes = next(ln for ln in lines if ln.startswith("top-1 outcomes"))
    assert "undetected 0, correct 3," in outcomes  # the pen's wrong grasp is the fourth
    # the three correct grasps lie on their rectangles; the crossed pen (J = 16/80) overlaps none
    assert ("orientation error of the 3 top-1 grasps that overlap a rectangle: median 0.0°"
            in out.stdout)
    assert (tmp_path / "f.png").stat().st_size > 5_000
    with (tmp_path / "out" / "eval_grasps.csv").open() as f:  # the same numbers, written
        written = {r["class"]: r for r in csv.DictReader(f)}
    assert (written["cup"]["apg_pct"], written["pen"]["apg_pct"]) == ("100.0", "25.0")
    assert (written["all"]["apg_pct"], written["all"]["top1_grasp_pct"]) == ("62.5", "75.0")
    assert "| pen | 2 | 25.0 |" in (tmp_path / "out" / "eval_grasps.md").read_text()
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["seed"] == 0 and record["arguments"]["split"] == "all"


def test_bad_prediction_entry_is_named(tmp_path):
    (tmp_path / "p.json").write_text(json.dumps([
        {"image_id": 1, "category_id": 1, "bbox": [0, 0, 5, 5], "score": 1,
         "grasp": [1, 1, 4, 2, 0]},
        {"image_id": 1, "category_id": 1, "bbox": [0, 0, 5, 5], "score": 1,
         "grasp": [1, 1, 0, 2, 0]}]))
    with pytest.raises(GraspDatasetError, match="entry 1: grasp"):
        load_predictions(tmp_path / "p.json", [1])
    with pytest.raises(GraspDatasetError, match="entry 0: image 1 is not in the dataset"):
        load_predictions(tmp_path / "p.json", [2], {2, 3})


def test_predictions_outside_the_split_are_counted_not_used(tmp_path):
    entry = {"category_id": 1, "bbox": [0, 0, 5, 5], "score": 1, "grasp": [1, 1, 4, 2, 0]}
    (tmp_path / "p.json").write_text(json.dumps([{**entry, "image_id": i} for i in (1, 2, 2)]))
    preds, n_other = load_predictions(tmp_path / "p.json", [1], {1, 2})
    assert n_other == 2 and [len(p.labels) for p in preds] == [1]
