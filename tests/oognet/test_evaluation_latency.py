"""The machine-readable summary of the OOGNet latency benchmark (:mod:`oognet.evaluation.latency`):
one line per timed model and frame size, and OOGNet's ratio to Faster R-CNN where both ran; and
the fast path's steps, each one change more than the one before."""

from __future__ import annotations

import inspect

from oognet.evaluation.latency import FAST_PATH_STEPS, frame_name, markdown, summary_lines
from oognet.model.inference import optimise_for_inference


def _row(model: str, frame: str, ms: float, benchmark: str = "inference") -> dict:
    return {"benchmark": benchmark, "model": model, "frame": frame, "median_ms": ms}


def test_summary_names_each_model_and_frame_and_their_ratio():
    rows = [_row("oognet_resnet101", "224", 300.0), _row("oognet_resnet18", "224", 50.0),
            _row("fasterrcnn_resnet50_fpn", "224", 120.0),
            _row("oognet_resnet101", "480x640", 900.0),
            _row("fasterrcnn_resnet50_fpn", "480x640", 450.0),
            _row("oognet_resnet101", "224", 5000.0, benchmark="train_step")]
    assert summary_lines(rows) == ["oognet_r101_224: 300.0 ms", "frcnn_r50_fpn_224: 120.0 ms",
                                   "ratio_224: 2.50", "oognet_r101_480x640: 900.0 ms",
                                   "frcnn_r50_fpn_480x640: 450.0 ms", "ratio_480x640: 2.00"]
    # without Faster R-CNN there is nothing to divide by
    assert summary_lines(rows[:2]) == ["oognet_r101_224: 300.0 ms"]


def test_frame_names():
    assert frame_name((224, 224)) == "224" and frame_name((480, 640)) == "480x640"


def test_the_markdown_names_the_frame_only_when_another_size_was_timed():
    row = {**_row("oognet_resnet101", "224", 300.0), "network_input_px": 224, "batch": 1,
           "p90_ms": 320.0, "detections": 10, "peak_memory_mb": "", "memory": ""}
    square = markdown([row]).splitlines()
    assert square[0].startswith("| benchmark | model | input (px) |")
    assert square[2] == "| inference | oognet_resnet101 | 224 | 1 | 300.0 | 320.0 | 10 |   |"
    wide = markdown([row, {**row, "frame": "480x640", "network_input_px": 480}]).splitlines()
    assert wide[0].startswith("| benchmark | model | frame | input (px) |")
    assert wide[3].startswith("| inference | oognet_resnet101 | 480x640 | 480 |")


def test_fast_path_steps_add_one_change_each_and_end_at_the_defaults():
    defaults = {k: v.default for k, v in
                inspect.signature(optimise_for_inference).parameters.items() if k != "model"}
    steps = list(FAST_PATH_STEPS.items())
    assert steps[0] == ("eager", None)
    resolved = [{**defaults, **options} for _, options in steps[1:]]
    first = resolved[0]  # batch norm folded, every later change off
    assert first["fold_bn"] is True and first["precision"] == "float32"
    assert not any(first[k] for k in ("pool_reduced", "channels_last", "split_pooling",
                                      "onednn_linear", "separable_pooling"))
    for before, after in zip(resolved[:-1], resolved[1:], strict=True):
        changed = {k for k in defaults if before[k] != after[k]}
        assert len(changed) == 1, changed
    assert resolved[-2] == defaults  # the float32 fast path as optimise_for_inference builds it
    assert resolved[-1] == {**defaults, "precision": "bfloat16"}
