"""bcirun.cli: the shared options and the outputs every script writes into --out."""

from __future__ import annotations

import json
from pathlib import Path

from bcirun.cli import RunOutputs, script_parser, write_outputs

DOC = """Make a table.

    python scripts/x.py --out DIR
"""


def test_the_parser_takes_help_from_the_docstring_and_documents_the_default_out():
    ap = script_parser(DOC, "outputs/x")
    assert ap.description == "Make a table."
    assert "python scripts/x.py" in ap.epilog
    assert "(default: outputs/x)" in ap.format_help()
    args = ap.parse_args([])
    assert args.out == Path("outputs/x") and args.seed == 0
    assert not hasattr(script_parser(DOC, "o", seed=None).parse_args([]), "seed")


def test_outputs_are_written_printed_and_recorded(tmp_path, capsys):
    args = script_parser(DOC, str(tmp_path)).parse_args(["--seed", "5"])
    outputs = RunOutputs(tables={"t.csv": [{"a": 1}]}, texts={"t.md": "| a |\n"},
                         printed="the table", record={"extra": [1, 2]})
    write_outputs(args.out, outputs, args)
    assert (tmp_path / "t.csv").read_text().splitlines() == ["a", "1"]
    assert (tmp_path / "t.md").read_text() == "| a |\n"
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["seed"] == 5 and record["arguments"]["out"] == str(tmp_path)
    assert record["extra"] == [1, 2] and record["code_version"]
    assert capsys.readouterr().out == f"the table\noutputs: {tmp_path}\n"
