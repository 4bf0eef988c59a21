"""Training curves from Lightning CSV logs (:mod:`oognet.curves`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from oognet.curves import (
    _smooth,
    epoch_mean_losses,
    latest_stage_log,
    plot_training_curves,
    read_metrics_csv,
)


def _write_log(path: Path, header: str, rows: list[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def test_blank_cells_read_as_nan(tmp_path):
    log = _write_log(tmp_path / "m.csv", "epoch,step,rpn/loss,val_mapg",
                     ["0,0,1.5,", "0,1,1.0,", "0,1,,0.25"])
    m = read_metrics_csv(log)
    np.testing.assert_array_equal(m["step"], [0, 1, 1])
    assert np.isnan(m["rpn/loss"][2]) and m["val_mapg"][2] == 0.25


def test_running_mean_by_hand():
    np.testing.assert_allclose(_smooth(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1, 2, 4, 6])


def test_latest_version_is_picked_and_plot_is_written(tmp_path):
    logs = tmp_path / "logs"
    head = "epoch,step,end_to_end/loss,end_to_end/loss_grasp,val_mapg"
    for v in (1, 10, 2):
        _write_log(logs / "end_to_end" / f"version_{v}" / "metrics.csv", head,
                   ["0,0,2.0,0.5,", "0,1,1.5,0.4,", "0,1,,,0.1", "1,2,1.0,0.3,", "1,3,,,0.3"])
    _write_log(logs / "rpn" / "version_0" / "metrics.csv", "epoch,step,rpn/loss",
               ["0,0,0.9", "0,1,0.7"])
    assert latest_stage_log(logs, "end_to_end").parent.name == "version_10"
    assert latest_stage_log(logs, "missing") is None
    out = plot_training_curves(logs, tmp_path / "curves.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_epoch_means_by_hand_rpn_stage_first(tmp_path):
    logs = tmp_path / "logs"
    _write_log(logs / "end_to_end" / "version_0" / "metrics.csv",
               "epoch,step,end_to_end/loss,val_mapg",
               ["0,0,2.0,", "0,1,1.0,", "0,1,,0.1", "1,2,0.5,", "1,3,0.25,", "1,3,,0.2"])
    _write_log(logs / "rpn" / "version_0" / "metrics.csv", "epoch,step,rpn/loss",
               ["0,0,0.9", "0,1,0.7", "1,2,0.3"])
    assert epoch_mean_losses(logs) == pytest.approx([0.8, 0.3, 1.5, 0.375])
    assert epoch_mean_losses(tmp_path / "none") == []
    _write_log(logs / "rpn" / "version_1" / "metrics.csv", "epoch,step,lr", ["0,0,0.1"])
    with pytest.raises(ValueError, match=r"version_1.metrics\.csv: no rpn/loss column"):
        epoch_mean_losses(logs)


def test_no_logs_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="logger=csv"):
        plot_training_curves(tmp_path, tmp_path / "c.png")
