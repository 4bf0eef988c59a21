"""The controller tables run end to end at a tiny size, write their traces and figures, and
their script writes the tables, the Markdown and the run record."""

import csv
import json
import subprocess
import sys
from pathlib import Path

from system.control.reporting import base_parser, scheme_parser
from system.control.tables import table_2_14, table_2_15, table_3_5

ROOT = Path(__file__).resolve().parents[2]


def test_table_2_14_with_a_fixed_lambda(tmp_path):
    args = base_parser(None, str(tmp_path), default_trials=1).parse_args(
        ["--decay", "1.5", "--reversal", "continuous"])
    outputs = table_2_14(args)
    rows = outputs.tables["table_2_14.csv"]
    assert len(rows) == 9 and {r["lambda"] for r in rows} == {1.5}
    assert "thesis_SR_pct" in rows[0] and (tmp_path / "traces_n3_T2.png").is_file()
    assert "| n=3, T=2 | 1.5 |" in outputs.printed
    assert outputs.record["lambda_star"]["n=3,T=2"] == 1.5


def test_tables_2_15_and_3_5_with_the_pade_lambda_rule(tmp_path):
    args = scheme_parser(None, str(tmp_path / "a")).parse_args(
        ["--trials", "1", "--lambda-rule", "loop"])
    rows = table_2_15(args).tables["table_2_15.csv"]
    assert [r["case"] for r in rows] == ["Only MI", "MI+ErrP", "Proposed (n=3, T=2)"]
    assert rows[-1]["lambda"] == 0.6  # Table 2.14's K/Ts rule on the Pade model, K = 5
    args = scheme_parser(None, str(tmp_path / "b")).parse_args(
        ["--trials", "1", "--lambda-rule", "dc", "--anticipate-stop"])
    rows = table_3_5(args).tables["table_3_5.csv"]
    assert len(rows) == 6 and (tmp_path / "b" / "fuzzy_membership.png").is_file()
    assert (tmp_path / "b" / "traces_fuzzy.png").is_file()


def test_the_script_writes_csv_markdown_and_the_run_record(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "control_table_2_15.py"), "--trials", "1",
         "--seed", "3", "--decay", "1.5", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (tmp_path / "table_2_15.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows][-1] == "Proposed (n=3, T=2)"
    markdown = (tmp_path / "table_2_15.md").read_text()
    assert "| Only MI |" in markdown and "| Only MI |" in proc.stdout
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["seed"] == 3 and record["arguments"]["decay"] == 1.5
    assert record["code_version"] and record["decoders"]["p300"]
