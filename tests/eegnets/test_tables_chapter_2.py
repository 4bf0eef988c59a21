"""The chapter-2 tables script: Tables 2.4, 2.5, 2.10-2.13 from real runs."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_chapter_2_tables(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "tables_chapter_2.py"), "--subjects", "1", "2",
         "--runs", "1", "--signals", "SSVEP", "MI", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (tmp_path / "table_2_4.csv").open() as f:
        t24 = {r["classifier"]: r for r in csv.DictReader(f)}
    assert set(t24) == {"Classical CSP + RBF-SVM", "FBCSP + LDA", "MPCSP + RBF-SVM"}
    assert all(float(r["train_s"]) > 0 for r in t24.values())
    with (tmp_path / "table_2_5_ssvep.csv").open() as f:
        avg = [r for r in csv.DictReader(f) if r["subject"] == "Avg"][0]
    assert float(avg["ca"]) > 60.0          # 3 stimuli: chance is 33 %
    text = (tmp_path / "tables_chapter_2.md").read_text()
    assert "Table 2.10" in text and "| SSVEP | ca |" in text and "| MI | ca |" in text
