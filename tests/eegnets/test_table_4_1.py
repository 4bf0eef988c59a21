"""The Table 4.1 / 4.3 script runs its rows and prints them beside the thesis."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_table_4_1_script_on_sklearn_rows(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "table_4_1.py"), "--subjects", "1", "2",
         "--runs", "2", "--rows", "LSVM", "KSVM-RBF", "SWLDA", "--out", str(tmp_path),
         "--override", "data.source.n_sessions=2"],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (tmp_path / "table_4_1.csv").open() as f:
        table = {(r["signal"], r["classifier"]): r for r in csv.DictReader(f)}
    assert set(table) == {("MI", "LSVM"), ("MI", "KSVM-RBF"), ("P300", "LSVM"),
                          ("P300", "KSVM-RBF"), ("P300", "SWLDA")}
    for r in table.values():
        assert float(r["ca"]) > 50.0 and float(r["thesis_ca"]) > 80.0
    # MI: 3 classes, chance 33 %; the CSP + SVM rows must learn
    assert float(table[("MI", "LSVM")]["kappa"]) > 0.3
    assert "| MI | CSP + CNN | not run |" in proc.stdout
    assert "Table 4.3" in proc.stdout and "| MI | ca | KSVM-RBF (" in proc.stdout
