"""The true-box probe of a Table 4.4 run (:mod:`oognet.evaluation.true_boxes`,
``scripts/grasps_on_true_boxes.py``) on a tiny-profile run of a toy dataset: every predictor
scores every test object once, OOGNet's rows carry the grasp loss and GR-ConvNet's do not, the
outputs are written, and bad paths are named."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from oognet.data.dataset import GraspDataset
from oognet.evaluation.table_4_4 import table_4_4
from oognet.evaluation.table_4_4_setup import Options
from oognet.evaluation.true_boxes import ambiguity_correlations, probe_run
from oognet.evaluation.true_boxes_report import per_class_markdown
from oognet.model.grasp_probe import OUTCOMES, PREDICTORS, ambiguous_target_shares

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "grasps_on_true_boxes.py"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, boxes_dataset) -> tuple[Path, Path, Path]:
    """A Table 4.4 tiny run with OOGNet and Faster R-CNN + GR-ConvNet: (run, ckpt, root)."""
    tmp = tmp_path_factory.mktemp("true_boxes")
    root = boxes_dataset(tmp / "boxes", n_images=6)
    run, ckpt = tmp / "run", tmp / "ckpt"
    table_4_4(Options(data_dir=tmp / "data", out=run, tiny=True, root=root, checkpoint_dir=ckpt,
                      no_progress=True, num_threads=1, device="cpu",
                      rows=["grconvnet_rgbd", "oognet"])).write()
    return run, ckpt, root


@pytest.mark.slow
def test_every_predictor_scores_every_test_object(tiny_run):
    run, _, root = tiny_run
    printed = subprocess.run([sys.executable, str(SCRIPT), "--run", str(run), "--num-threads",
                              "1"], capture_output=True, text=True, check=True).stdout
    out = run / "true_boxes"
    with (out / "grasps_on_true_boxes.csv").open() as f:
        rows = [{k: v if k == "predictor" else float(v) for k, v in r.items()}
                for r in csv.DictReader(f)]
    settings = json.loads((run / "settings.json").read_text())
    test = GraspDataset(root, settings["test_ids"])
    n_objects = sum(len(set(test[i]["target"]["grasp_object"].tolist()))
                    for i in range(len(test)))
    names = [r["predictor"] for r in rows]
    assert names[:3] == list(PREDICTORS) and names[3].startswith("Faster R-CNN + GR-ConvNet")
    for written, computed in zip(rows, probe_run(run).rows, strict=True):  # the package's
        assert written.pop("predictor") == computed.pop("predictor")
        assert written == pytest.approx(computed, nan_ok=True)
    for r in rows:
        assert r["objects"] == n_objects > 0
        shares = sum(r[f"{o.replace(' ', '_')}_pct"] for o in OUTCOMES)
        assert shares == pytest.approx(100.0)
    for r in rows[:3]:  # OOGNet's codes: a loss, its parts summing to it, best <= nearest
        parts = sum(r[f"loss_{p}"] for p in ("x", "y", "w", "h", "angle"))
        assert r["loss_nearest"] == pytest.approx(parts) and r["no_grasp_pct"] == 0.0
        assert r["loss_best"] <= r["loss_nearest"] + 1e-9
    assert math.isnan(rows[3]["loss_nearest"]) and math.isnan(rows[3]["loss_best"])
    record = json.loads((out / "run.json").read_text())
    assert record["source_run"]["test_ids"] == settings["test_ids"]
    assert record["oognet_checkpoint"].endswith("oognet.pt") and record["code_version"]
    assert record["arguments"]["run"] == str(run)
    assert "| predictor | objects | correct % |" in (out / "grasps_on_true_boxes.md").read_text()
    assert (out / "grasps_on_true_boxes.md").read_text() in printed
    assert (out / "grasps_on_true_boxes_per_class.md").read_text() in printed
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
def test_missing_run_and_checkpoints_are_named(tiny_run, tmp_path):
    run, _, root = tiny_run
    with pytest.raises(FileNotFoundError, match="settings.json not found"):
        probe_run(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no OOGNet checkpoint in"):
        probe_run(run, checkpoint_dir=empty)
    with pytest.raises(FileNotFoundError, match="name it with --root"):
        probe_run(run, root=tmp_path / "nowhere")


def test_ambiguity_correlation_ranks_the_classes_by_their_lead():
    """Leads over the class mean of 30, 10 and -10 points in classes of 0, 50 and 100 %
    ambiguous targets: rank correlation -1; a class without training objects (NaN) is left
    out, and two classes are too few."""
    rows = [{"class": c, "predictor": p, "objects": 10, "correct_pct": v,
             "ambiguous_targets_pct": a}
            for c, a, mean, model in [("a", 0.0, 40.0, 70.0), ("b", 50.0, 50.0, 60.0),
                                      ("c", 100.0, 80.0, 70.0), ("d", math.nan, 0.0, 100.0)]
            for p, v in (("class mean", mean), ("OOGNet", model))]
    assert ambiguity_correlations(rows) == {"OOGNet": pytest.approx(-1.0)}
    assert math.isnan(ambiguity_correlations(rows[:4])["OOGNet"])
    assert "OOGNet -1.00" in per_class_markdown(rows)
