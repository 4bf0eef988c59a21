"""Table 4.4 over seeds (:mod:`oognet.evaluation.seeds`, ``scripts/table_4_4_seeds.py``) on
run folders written here with hand-picked numbers: the statistics and paired differences
against hand-computed values, and refusals that name the field and folder at fault."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from oognet.evaluation.seeds import (
    check_comparable,
    compare_seeds,
    describe,
    detector_rate,
    load_run,
    oognet_rate,
    t_interval,
)
from oognet.evaluation.seeds_report import markdown, true_boxes_figure

BASELINE = "Faster-RCNN (RGB) + GR-ConvNet (RGB-D)"
SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "table_4_4_seeds.py"


def summary(*runs: Path, rows: list[str] | None = None) -> str:
    """The Markdown summary of ``runs`` (after the comparability check)."""
    return markdown(compare_seeds(runs, rows))


def _write_run(folder: Path, seed: int, baseline_mapg: float, oognet_mapg: float,
               more_overrides: tuple[str, ...] = (), **settings_changes) -> Path:
    """A folder as scripts/table_4_4.py writes it, reduced to the fields the summary reads;
    ``more_overrides`` are appended to OOGNet's."""
    folder.mkdir(parents=True)
    settings = {"seed": seed, "profile": "cpu", "optimizer_steps": 576, "epochs": 12,
                "batch_size": 4, "pretrained": False, "grasp_score_threshold": 0.25,
                "device": "cpu", "train_ids": list(range(192)),
                "oognet_overrides": ["experiment=oognet_cpu", "data.max_train_images=128",
                                     f"data.root=/data/copy{seed}", f"seed={seed}",
                                     "data.max_train_images=192", "model.box_head=resnet",
                                     *more_overrides],
                "versions": {"torch": "2.14.1"}, "machine": "AMD EPYC",
                "dataset_sha256": "ab" * 32}
    settings.update(settings_changes)
    (folder / "settings.json").write_text(json.dumps(settings))
    rows = [(BASELINE, "grconvnet_rgbd", baseline_mapg, 72.1, 13.0, 46.9, True),
            ("OOGNet (RGB-D)", "oognet", oognet_mapg, 80.4, 0.8, 11.1, False)]
    with (folder / "table_4_4.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["algorithm", "key", "mapg", "thesis_mapg", "fps", "thesis_fps",
                    "box_ap50", "top1_grasp", "loaded", "input_size"])
        for name, key, mapg, t_mapg, fps, t_fps, loaded in rows:
            w.writerow([name, key, mapg, t_mapg, fps, t_fps, 2 * mapg, 30.0, loaded, 128])
    return folder


def test_statistics_and_paired_differences_match_hand_computation(tmp_path):
    runs = [_write_run(tmp_path / "s2", 2, 10.0, 16.0),  # given out of seed order
            _write_run(tmp_path / "s0", 0, 16.0, 13.0),
            _write_run(tmp_path / "s1", 1, 10.0, 17.0)]
    printed = subprocess.run([sys.executable, str(SCRIPT), *map(str, runs), "--out",
                              str(tmp_path / "out")], capture_output=True, text=True,
                             check=True).stdout  # the command line, end to end
    text = (tmp_path / "out" / "table_4_4_seeds.md").read_text()
    lines = {ln["key"]: ln for ln in csv.DictReader((tmp_path / "out" / "table_4_4_seeds.csv")
                                                    .open())}
    base, oog = lines["grconvnet_rgbd"], lines["oognet"]
    assert base["seeds"] == "0 1 2" and int(base["n"]) == 3
    assert float(base["mapg_mean"]) == pytest.approx(12.0)
    assert float(base["mapg_sd"]) == pytest.approx(math.sqrt(12.0))  # (16+4+4) / 2
    assert (float(base["mapg_min"]), float(base["mapg_max"])) == (10.0, 16.0)
    assert float(oog["mapg_mean"]) == pytest.approx(46.0 / 3)
    assert float(oog["box_ap50_mean"]) == pytest.approx(2 * 46.0 / 3)
    assert float(oog["thesis_mapg"]) == 80.4 and float(base["thesis_fps"]) == 46.9
    # differences -3, +7, +6: mean 10/3, variance (361 + 121 + 64) / 9 / 2 = 91/3;
    # t(0.975, 2 dof) = 4.302653
    half = 4.302653 * math.sqrt(91.0 / 3.0) / math.sqrt(3.0)
    assert "seed 0: -3.0, seed 1: +7.0, seed 2: +6.0" in text
    assert f"[{10 / 3 - half:+.1f}, {10 / 3 + half:+.1f}]" in text
    assert "OOGNet ahead in 2 of 3 seeds" in text
    assert "seed 0: " + BASELINE in text  # rows loaded from checkpoints are named
    assert "| 2 | 10.0 | 16.0 |" in text
    assert (tmp_path / "out" / "table_4_4_seeds.png").read_bytes()[:4] == b"\x89PNG"
    assert text in printed
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["arguments"]["runs"] == list(map(str, runs)) and record["code_version"]
    assert "rendered images (SHA-256): not recorded." in text
    # records without 'oognet_lr' / 'detector_lr': the rate of oognet_cpu.yaml (1e-3)
    assert ("OOGNet learning rate: 0.001 in every run (each run: the config's rate read from "
            "configs/, as the record predates settings.json 'oognet_lr').") in text
    assert ("Faster R-CNN learning rate: 0.001 in every run (each run: OOGNet's recipe read "
            "from configs/, as the record predates settings.json 'detector_lr').") in text


def test_images_hashes_are_listed_per_seed_only_when_they_differ(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0, images_sha256="12" * 32)
    b = _write_run(tmp_path / "b", 1, 11.0, 12.0, images_sha256="12" * 32)
    same = summary(a, b)
    assert "rendered images (SHA-256): the same in every run." in same
    c = _write_run(tmp_path / "c", 2, 11.0, 12.0, images_sha256="34" * 32)
    differ = summary(a, c)
    assert "differ between runs: seed 0: 12121212, seed 2: 34343434." in differ
    d = _write_run(tmp_path / "d", 3, 11.0, 12.0)
    partly = summary(a, d)
    assert "differ between runs: seed 0: 12121212, seed 3: not recorded." in partly


def test_describe_of_one_value_has_no_spread():
    d = describe([4.0])
    assert d["mean"] == d["min"] == d["max"] == 4.0 and math.isnan(d["sd"])


def test_t_interval_of_equal_values_is_the_value():
    assert t_interval([1.5, 1.5, 1.5]) == (1.5, 1.5)
    low, high = t_interval([1.0, 3.0])  # mean 2, sem 1, t(0.975, 1 dof) = 12.7062
    assert (low, high) == pytest.approx((2 - 12.7062, 2 + 12.7062), abs=1e-3)


@pytest.mark.parametrize(("change", "named"), [
    ({"optimizer_steps": 1152}, "'optimizer_steps'"),
    ({"profile": "full"}, "'profile'"),
    ({"train_ids": list(range(128))}, "number of training images"),
    ({"oognet_overrides": ["experiment=oognet_cpu", "model.box_head=mlp"]},
     "OOGNet's overrides"),
    ({"dataset_sha256": "cd" * 32}, "different datasets"),
    ({"detector_lr": {"lr": 3e-4, "given": [1e-3, 3e-4], "val_box_ap50": {"0.001": 40.0,
                                                                      "0.0003": 55.0}}},
     "Faster R-CNN learning rate"),
    ({"oognet_lr": {"lr": 3e-4, "given": [1e-3, 3e-4], "val_mapg": {"0.001": 6.8,
                                                                   "0.0003": 8.1}}},
     "OOGNet's learning rate"),
])
def test_runs_that_differ_in_more_than_the_seed_are_refused(tmp_path, change, named):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)
    b = _write_run(tmp_path / "b", 1, 11.0, 12.0, **change)
    with pytest.raises(ValueError, match=named) as err:
        compare_seeds([a, b])
    assert str(b) in str(err.value)


def test_the_detector_rate_kept_counts_not_how_it_was_found(tmp_path):
    grid = {"lr": 3e-4, "given": [1e-3, 3e-4, 1e-4],
            "val_box_ap50": {"0.001": 30.0, "0.0003": 60.0, "0.0001": 50.0}}
    given = load_run(_write_run(tmp_path / "a", 0, 10.0, 12.0, detector_lr={
        "lr": 3e-4, "given": [3e-4], "val_box_ap50": None}))
    chosen = load_run(_write_run(tmp_path / "b", 1, 11.0, 12.0, detector_lr=grid))
    check_comparable([given, chosen])  # the same rate, found two ways: comparable
    assert detector_rate(given).lr == detector_rate(chosen).lr == 3e-4
    assert detector_rate(given).how == "given"
    assert all(f"{lr:g}" in detector_rate(chosen).how for lr in grid["given"])
    other = _write_run(tmp_path / "c", 2, 11.0, 12.0, detector_lr={**grid, "lr": 1e-3})
    with pytest.raises(ValueError, match="Faster R-CNN learning rate") as err:
        check_comparable([given, load_run(other)])
    assert "0.0003" in str(err.value) and "0.001" in str(err.value) and str(other) in str(err.value)


def test_the_oognet_rate_kept_counts_not_how_it_was_found(tmp_path):
    grid = {"lr": 1e-3, "given": [1e-3, 3e-4], "val_mapg": {"0.001": 9.0, "0.0003": 8.0}}
    old = load_run(_write_run(tmp_path / "a", 0, 10.0, 12.0))  # no 'oognet_lr': oognet_cpu's
    chosen = load_run(_write_run(tmp_path / "b", 1, 11.0, 12.0, oognet_lr=grid,
                                 more_overrides=("model.optimizer.lr=0.001",)))  # as --oognet-lr
    check_comparable([old, chosen])
    assert oognet_rate(old).lr == old.configured_rate == oognet_rate(chosen).lr == 1e-3
    assert "predates" in oognet_rate(old).how and "0.0003" in oognet_rate(chosen).how
    # an old record's own --override of the rate is its rate, and Faster R-CNN's recipe
    given = load_run(_write_run(tmp_path / "c", 2, 11.0, 12.0,
                                oognet_lr={"lr": 3e-4, "given": [3e-4], "val_mapg": None},
                                detector_lr={"lr": 3e-4, "given": [3e-4], "val_box_ap50": None}))
    overridden = load_run(_write_run(tmp_path / "d", 3, 11.0, 12.0,
                                     more_overrides=("model.optimizer.lr=3e-4",)))
    check_comparable([given, overridden])
    assert oognet_rate(overridden).lr == detector_rate(overridden).lr == 3e-4
    assert oognet_rate(given).how == detector_rate(given).how == "given"
    with pytest.raises(ValueError, match="OOGNet's learning rate") as err:
        check_comparable([old, given])
    assert "0.0003" in str(err.value) and str(given.folder) in str(err.value)


def test_an_old_record_whose_overrides_do_not_compose_is_named(tmp_path):
    gone = ("model.no_such_key=1",)  # a key configs/ no longer has
    runs = [_write_run(tmp_path / "a", 0, 10.0, 12.0, more_overrides=gone),
            _write_run(tmp_path / "b", 1, 11.0, 12.0, more_overrides=gone)]
    with pytest.raises(ValueError, match="'oognet_overrides'.*do not compose") as err:
        compare_seeds(runs)
    assert any(str(run / "settings.json") in str(err.value) for run in runs)  # the file


def test_progress_bar_and_dataset_path_overrides_do_not_count(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)  # each run has its own data.root and seed
    b = _write_run(tmp_path / "b", 1, 11.0, 12.0,
                   more_overrides=("trainer.enable_progress_bar=false",))
    comparison = compare_seeds([a, b])
    assert [r.seed for r in comparison.runs] == [0, 1]
    assert [ln["n"] for ln in comparison.lines] == [2, 2]
    c = _write_run(tmp_path / "c", 2, 11.0, 12.0, more_overrides=("data.num_workers=3",))
    with pytest.raises(ValueError, match="OOGNet's overrides") as err:  # any other key counts
        compare_seeds([a, c])
    assert "num_workers" in str(err.value)


def test_a_repeated_seed_and_a_missing_file_are_named(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)
    b = _write_run(tmp_path / "b", 0, 11.0, 12.0)
    with pytest.raises(ValueError, match="seed 0 appears in more than one run"):
        compare_seeds([a, b])
    (b / "table_4_4.csv").unlink()
    with pytest.raises(FileNotFoundError, match="table_4_4.csv"):
        load_run(b)


def test_a_bad_cell_names_file_line_and_column(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)
    text = (a / "table_4_4.csv").read_text().replace("13.0", "fast", 1)
    (a / "table_4_4.csv").write_text(text)
    with pytest.raises(ValueError, match=r"table_4_4.csv, line 2, column 'fps'"):
        load_run(a)


def _write_probe(run: Path, shares: dict[str, float]) -> None:
    """``true_boxes/grasps_on_true_boxes.csv`` as scripts/grasps_on_true_boxes.py writes it,
    reduced to the columns the summary reads."""
    (run / "true_boxes").mkdir()
    with (run / "true_boxes" / "grasps_on_true_boxes.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["predictor", "objects", "correct_pct", "angle_pct"])
        for name, share in shares.items():
            w.writerow([name, 555, share, 10.0])


def test_true_box_shares_and_oognet_leads_match_hand_computation(tmp_path):
    runs = [_write_run(tmp_path / "s0", 0, 10.0, 12.0), _write_run(tmp_path / "s1", 1, 11.0, 12.0),
            _write_run(tmp_path / "s2", 2, 12.0, 12.0), _write_run(tmp_path / "s3", 3, 9.0, 12.0)]
    gr = "Faster R-CNN + GR-ConvNet (its grasps, 4.7.3 association)"
    _write_probe(runs[0], {"OOGNet": 38.0, "class mean": 40.0, gr: 45.0})
    _write_probe(runs[1], {"OOGNet": 37.0, "class mean": 41.0, gr: 44.0})
    _write_probe(runs[2], {"OOGNet": 36.0, "class mean": 36.0})  # GR-ConvNet not probed
    comparison = compare_seeds(runs)
    text = markdown(comparison)
    assert "| seed | OOGNet | class mean |" in text  # only the predictors every probe has
    assert "| 1 | 37.0 | 41.0 |" in text
    # leads -2, -4, 0: mean -2, sd 2, t(0.975, 2 dof) = 4.302653
    half = 4.302653 * 2.0 / math.sqrt(3.0)
    assert (f"OOGNet minus class mean on the true boxes (points): seed 0: -2.0, seed 1: -4.0, "
            f"seed 2: +0.0; mean -2.0, 95 % t-interval [{-2 - half:+.1f}, {-2 + half:+.1f}]; "
            f"OOGNet ahead in 0 of 3 seeds.") in text
    assert "Not probed on the true boxes: seed(s) 3." in text
    lines = {ln["predictor"]: ln for ln in comparison.true_box_lines}
    assert set(lines) == {"OOGNet", "class mean"}
    cm = lines["class mean"]
    assert cm["seeds"] == "0 1 2" and cm["correct_pct_mean"] == pytest.approx(39.0)
    assert cm["oognet_lead_mean"] == pytest.approx(-2.0)
    assert cm["oognet_lead_high"] == pytest.approx(-2 + half, abs=1e-4)
    assert math.isnan(lines["OOGNet"]["oognet_lead_mean"])
    (axes,) = true_boxes_figure(comparison).axes  # one group of dots per predictor probed
    assert [t.get_text() for t in axes.get_xticklabels()] == ["OOGNet", "class mean"]


def test_rows_restrict_the_comparison_and_a_missing_row_is_named(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)
    b = _write_run(tmp_path / "b", 1, 11.0, 14.0)
    lines = (b / "table_4_4.csv").read_text().splitlines()
    (b / "table_4_4.csv").write_text("\n".join([lines[0], lines[2]]) + "\n")  # OOGNet alone
    with pytest.raises(ValueError, match="differs"):  # without --rows: refused
        compare_seeds([a, b])
    text = summary(a, b, rows=["oognet"])
    assert "| 1 | 14.0 |" in text and BASELINE not in text
    assert "Faster R-CNN learning rate" not in text  # no combined row compared
    with pytest.raises(KeyError, match=r"table_4_4.csv: no row 'grconvnet_rgbd'") as err:
        compare_seeds([a, b], ["grconvnet_rgbd"])
    assert str(b) in str(err.value)


def test_a_bad_true_box_share_names_file_line_and_column(tmp_path):
    a = _write_run(tmp_path / "a", 0, 10.0, 12.0)
    _write_probe(a, {"OOGNet": 38.0})
    path = a / "true_boxes" / "grasps_on_true_boxes.csv"
    path.write_text(path.read_text().replace("38.0", "n/a"))
    with pytest.raises(ValueError, match=r"grasps_on_true_boxes.csv, line 2, column "
                                         r"'correct_pct'"):
        load_run(a)
