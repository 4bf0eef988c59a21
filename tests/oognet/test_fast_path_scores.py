"""The fast-path mAPg check (:mod:`oognet.evaluation.fast_path_scores`) scores a saved
checkpoint on the datamodule's test split through the eager model and both fast paths."""

from __future__ import annotations

import torch

from oognet.data.datamodule import split_image_ids
from oognet.evaluation.fast_path_scores import PATHS, fast_path_mapg, mapg_report
from oognet.model import oognet, save_oognet


def test_scores_every_path_on_the_test_split(tmp_path, boxes_dataset):
    root = boxes_dataset(tmp_path / "boxes", n_images=10)
    torch.manual_seed(0)
    model = oognet(2, backbone="resnet18", pretrained=False, class_names=["red_box", "blue_box"],
                   min_size=64, max_size=96, rpn_post_nms_top_n=(100, 8)).eval()
    checkpoint = save_oognet(model, tmp_path / "oognet.pt")
    rows = fast_path_mapg(checkpoint, root, seed=3, train_fraction=0.7)
    assert [r["key"] for r in rows] == list(PATHS)
    assert [r["path"] for r in rows] == [name for name, _ in PATHS.values()]
    test_ids = split_image_ids(list(range(10)), 3, 0.7)[1]
    assert all(r["test_images"] == len(test_ids) == 3 for r in rows)
    assert all(0.0 <= r["mapg_pct"] <= 100.0 for r in rows)
    assert rows[0]["mapg_pct"] == rows[1]["mapg_pct"]  # float32 fast path: the eager outputs
    table, lines = mapg_report(rows)
    assert table.count("\n") == 2 + len(PATHS)  # header, rule, one line per path
    assert lines == [f"mapg_{r['key']}: {r['mapg_pct']} %" for r in rows]
