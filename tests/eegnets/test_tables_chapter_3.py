"""The chapter-3 tables script: Table 3.1 and Tables 3.2-3.4 from real runs."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_chapter_3_tables(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "tables_chapter_3.py"), "--subjects", "1", "2",
         "--runs", "1", "--signals", "MI", "SSVEP", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (tmp_path / "table_3_1.csv").open() as f:
        t31 = {(r["signal"], r["classifier"]): r for r in csv.DictReader(f)}
    assert len(t31) == 7 + 6 and ("SSVEP", "CCA") in t31
    assert t31[("SSVEP", "PSD(Welch) SNR+Threshold (ours)")]["thesis_ca"] == ""  # no thesis row
    assert float(t31[("SSVEP", "PSD(Welch)+LSVM")]["ca"]) > 60.0     # chance 33 %
    assert float(t31[("MI", "CSP+KSVM-RBF")]["thesis_ca"]) == 91.31
    assert (tmp_path / "table_3_2.csv").is_file() and (tmp_path / "table_3_4.csv").is_file()
    assert "Table 3.4: SSVEP" in proc.stdout
