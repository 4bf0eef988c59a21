"""Result tables: dict rows to CSV and JSON files (atomically), and Markdown tables."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from bcirun.files import atomic_write_text


def csv_text(rows: Sequence[Mapping[str, Any]]) -> str:
    """``rows`` as CSV text; the columns are the union of the rows' keys in order of first
    appearance, a row without a key leaves its cell empty. Raises ``ValueError`` on no rows
    (a CSV without a header says nothing)."""
    if not rows:
        raise ValueError("no rows to write as CSV")
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def write_csv(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``rows`` to ``path`` as CSV (see :func:`csv_text`) atomically; an empty ``rows``
    is a ``ValueError`` that names ``path``, and nothing is written."""
    if not rows:
        raise ValueError(f"no rows to write to {path}")
    return atomic_write_text(path, csv_text(rows))


def write_json(path: str | os.PathLike[str], payload: Any) -> Path:
    """Write ``payload`` to ``path`` as indented JSON atomically (values JSON does not know,
    such as paths and numpy scalars, are written with ``str``)."""
    return atomic_write_text(path, json.dumps(payload, indent=2, default=str) + "\n")


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub Markdown table: ``header`` and each row as ``| a | b |`` lines, separated by
    ``|---|---|``; cells are written with ``str`` (format numbers before). A row with another
    length than the header is a ``ValueError``. Returns the lines joined by newlines, without
    a trailing newline."""
    header = [str(h) for h in header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for k, row in enumerate(rows):
        cells = [str(c) for c in row]
        if len(cells) != len(header):
            raise ValueError(f"row {k} has {len(cells)} cells, the header {len(header)}: "
                             f"{cells}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
