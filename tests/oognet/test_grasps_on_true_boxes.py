"""scripts/grasps_on_true_boxes.py on a ``scripts/table_4_4.py --tiny`` run of a toy dataset:
every predictor scores every test object once, OOGNet's rows carry the grasp loss and
GR-ConvNet's do not, the outputs are written, and bad paths are named."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from oognet.data.dataset import GraspDataset
from oognet.model.grasp_probe import OUTCOMES, PREDICTORS, ambiguous_target_shares


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, boxes_dataset, script_module) -> tuple[Path, Path, Path]:
    """A Table 4.4 ``--tiny`` run with OOGNet and Faster R-CNN + GR-ConvNet: (run, ckpt, root)."""
    tmp = tmp_path_factory.mktemp("true_boxes")
    root = boxes_dataset(tmp / "boxes", n_images=6)
    run, ckpt = tmp / "run", tmp / "ckpt"
    script_module("table_4_4").main(["--tiny", "--root", str(root), "--checkpoint-dir", str(ckpt),
                               "--no-progress", "--num-threads", "1", "--device", "cpu",
                               "--rows", "grconvnet_rgbd", "oognet", "--out", str(run)])
    return run, ckpt, root


@pytest.mark.slow
def test_every_predictor_scores_every_test_object(tiny_run, capsys, script_module):
    run, _, root = tiny_run
    rows = script_module("grasps_on_true_boxes").main(["--run", str(run), "--num-threads", "1"])
    out = run / "true_boxes"
    settings = json.loads((run / "settings.json").read_text())
    test = GraspDataset(root, settings["test_ids"])
    n_objects = sum(len(set(test[i]["target"]["grasp_object"].tolist()))
                    for i in range(len(test)))
    names = [r["predictor"] for r in rows]
    assert names[:3] == list(PREDICTORS) and names[3].startswith("Faster R-CNN + GR-ConvNet")
    with (out / "grasps_on_true_boxes.csv").open() as f:
        written = list(csv.DictReader(f))
    assert [r["predictor"] for r in written] == names
    for r in rows:
        assert r["objects"] == n_objects > 0
        shares = sum(r[f"{o.replace(' ', '_')}_pct"] for o in OUTCOMES)
        assert shares == pytest.approx(100.0)
    for r in rows[:3]:  # OOGNet's codes: a loss, its parts summing to it, best <= nearest
        parts = sum(r[f"loss_{p}"] for p in ("x", "y", "w", "h", "angle"))
        assert r["loss_nearest"] == pytest.approx(parts) and r["no_grasp_pct"] == 0.0
        assert r["loss_best"] <= r["loss_nearest"] + 1e-9
    assert math.isnan(rows[3]["loss_nearest"]) and math.isnan(rows[3]["loss_best"])
    record = json.loads((out / "settings.json").read_text())
    assert record["source_run"]["test_ids"] == settings["test_ids"]
    assert record["oognet_checkpoint"].endswith("oognet.pt") and record["code"]
    assert "| predictor | objects | correct % |" in (out / "grasps_on_true_boxes.md").read_text()
    printed = capsys.readouterr().out
    assert "Grasps on the true boxes of" in printed and "per class" in printed
    with (out / "grasps_on_true_boxes_per_class.csv").open() as f:
        per_class = list(csv.DictReader(f))
    for name, r in zip(names, rows, strict=True):  # each object counted in its one class
        of_predictor = [c for c in per_class if c["predictor"] == name]
        assert sum(int(c["objects"]) for c in of_predictor) == r["objects"]
        assert set(c["class"] for c in of_predictor) <= set(settings["classes"])
        correct = sum(float(c["correct_pct"]) * int(c["objects"]) for c in of_predictor)
        assert correct / r["objects"] == pytest.approx(r["correct_pct"])
    train = GraspDataset(root, settings["train_ids"])
    shares = ambiguous_target_shares((train[i] for i in range(len(train))),
                                     len(settings["classes"]))
    for c in per_class:  # a class's share of ambiguous training targets, on each of its rows
        expected = shares[settings["classes"].index(c["class"])]
        assert float(c["ambiguous_targets_pct"]) == pytest.approx(expected, nan_ok=True)
    assert "| class | objects | ambiguous |" in (
        out / "grasps_on_true_boxes_per_class.md").read_text()
    assert (out / "grasps_on_true_boxes_per_class.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_missing_run_and_checkpoints_are_named(tiny_run, tmp_path, script_module):
    run, _, root = tiny_run
    script = script_module("grasps_on_true_boxes")
    with pytest.raises(FileNotFoundError, match="settings.json not found"):
        script.main(["--run", str(tmp_path)])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no OOGNet checkpoint in"):
        script.main(["--run", str(run), "--checkpoint-dir", str(empty)])
    with pytest.raises(FileNotFoundError, match="name it with --root"):
        script.main(["--run", str(run), "--root", str(tmp_path / "nowhere")])


def test_ambiguity_correlation_ranks_the_classes_by_their_lead(script_module):
    """Leads over the class mean of 30, 10 and -10 points in classes of 0, 50 and 100 %
    ambiguous targets: rank correlation -1; a class without training objects (NaN) is left
    out, and two classes are too few."""
    script = script_module("grasps_on_true_boxes")
    rows = [{"class": c, "predictor": p, "objects": 10, "correct_pct": v,
             "ambiguous_targets_pct": a}
            for c, a, mean, model in [("a", 0.0, 40.0, 70.0), ("b", 50.0, 50.0, 60.0),
                                      ("c", 100.0, 80.0, 70.0), ("d", math.nan, 0.0, 100.0)]
            for p, v in (("class mean", mean), ("OOGNet", model))]
    assert script.ambiguity_correlations(rows) == {"OOGNet": pytest.approx(-1.0)}
    assert math.isnan(script.ambiguity_correlations(rows[:4])["OOGNet"])
    assert "OOGNet -1.00" in script.per_class_markdown(rows)
