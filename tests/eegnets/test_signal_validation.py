"""The signal-validation script: Tables 2.6-2.9 and Figs. 2.21-2.23 from synthetic data."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_signal_validation_writes_tables_and_figures(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "signal_validation.py"),
                           "--subjects", "1", "2", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("fig_2_21_p300.png", "fig_2_22_ssvep_psd.png", "fig_2_23_erd.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    with (tmp_path / "tables_2_7_2_8.csv").open() as f:
        rows = {r["signal"]: r for r in csv.DictReader(f)}
    # the synthetic population's mean P300 latency lies in the window the generator claims
    assert 300 < float(rows["p300"]["population_mean"]) < 420
    assert float(rows["p300"]["thesis_population_mean"]) == 360.0
    with (tmp_path / "table_2_6_latencies.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 6
    assert "| p300 (ms) |" in proc.stdout
