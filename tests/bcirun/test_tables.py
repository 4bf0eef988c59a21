"""bcirun.tables: CSV columns are the union of the rows' keys, empty tables are refused, and
Markdown tables have one line per row with cells written as given."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from bcirun.tables import csv_text, markdown_table, write_csv, write_json


def test_csv_columns_are_the_union_of_keys_in_first_seen_order(tmp_path):
    path = write_csv(tmp_path / "sub" / "t.csv", [{"a": 1, "b": 2}, {"c": 3, "a": 4}])
    with path.open() as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert reader.fieldnames == ["a", "b", "c"]
    assert rows == [{"a": "1", "b": "2", "c": ""}, {"a": "4", "b": "", "c": "3"}]
    assert path.read_bytes().decode() == csv_text([{"a": 1, "b": 2}, {"c": 3, "a": 4}])


def test_an_empty_table_is_refused_and_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="t.csv"):
        write_csv(tmp_path / "t.csv", [])
    assert not (tmp_path / "t.csv").exists()
    with pytest.raises(ValueError):
        csv_text([])


def test_json_writes_values_json_does_not_know_as_text(tmp_path):
    path = write_json(tmp_path / "r.json", {"out": Path("/x/y"), "n": np.int64(3), "k": [1.5]})
    assert json.loads(path.read_text()) == {"out": "/x/y", "n": "3", "k": [1.5]}
    assert path.read_text().endswith("}\n")


def test_markdown_table_lines():
    text = markdown_table(["a", "b"], [[1, "x"], [2.5, ""]])
    assert text.splitlines() == ["| a | b |", "|---|---|", "| 1 | x |", "| 2.5 |  |"]
    assert markdown_table(["only"], []) == "| only |\n|---|"


def test_a_row_of_another_length_is_refused():
    with pytest.raises(ValueError, match="row 1 has 1 cells"):
        markdown_table(["a", "b"], [[1, 2], [3]])
