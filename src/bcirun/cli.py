"""The one command-line convention of the project's scripts: ``--out DIR`` (default shown in
``--help``) and ``--seed N``, a description from the script's docstring, and the same outputs
in ``--out`` for every run: the CSV tables, the Markdown text, and ``run.json`` recording the
seed, the arguments and the code version, so that a table can be traced and rerun."""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bcirun.files import atomic_write_text
from bcirun.provenance import run_record
from bcirun.tables import write_csv, write_json

RUN_RECORD = "run.json"


@dataclass
class RunOutputs:
    """What one run of a script produced.

    Attributes
    ----------
    tables : dict of str to list of dict
        CSV file name (relative to ``--out``) -> rows.
    texts : dict of str to str
        Text file name (Markdown tables) -> content.
    printed : str
        What the script prints at the end (usually the Markdown tables).
    record : dict
        Entries added to ``run.json`` beside the seed, arguments and code version.
    """

    tables: dict[str, Sequence[Mapping[str, Any]]] = field(default_factory=dict)
    texts: dict[str, str] = field(default_factory=dict)
    printed: str = ""
    record: dict[str, Any] = field(default_factory=dict)


def script_parser(doc: str | None, default_out: str | Path, *, seed: int | None = 0
                  ) -> argparse.ArgumentParser:
    """An argument parser with the shared options.

    Parameters
    ----------
    doc : str
        The script's module docstring; its first line is the ``--help`` description, the
        rest is shown as the epilog.
    default_out : str or Path
        Default of ``--out``, the folder the outputs are written into.
    seed : int or None
        Default of ``--seed``; ``None`` leaves the option out (a script without randomness).

    Returns
    -------
    argparse.ArgumentParser
    """
    first, _, rest = (doc or "").strip().partition("\n")
    ap = argparse.ArgumentParser(description=first, epilog=rest.strip() or None,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path(default_out),
                    help=f"output folder (default: {default_out})")
    if seed is not None:
        ap.add_argument("--seed", type=int, default=seed, help=f"random seed (default: {seed})")
    return ap


def write_outputs(out: str | Path, outputs: RunOutputs,
                  args: argparse.Namespace | Mapping[str, Any]) -> Path:
    """Write ``outputs`` into ``out`` (each file atomically) and ``run.json``
    (:func:`bcirun.provenance.run_record` of ``args`` with ``outputs.record``); print
    ``outputs.printed`` and the folder. Returns ``out``."""
    out = Path(out)
    for name, rows in outputs.tables.items():
        write_csv(out / name, rows)
    for name, text in outputs.texts.items():
        atomic_write_text(out / name, text)
    arguments = vars(args) if isinstance(args, argparse.Namespace) else args
    write_json(out / RUN_RECORD, run_record(arguments, **outputs.record))
    if outputs.printed:
        print(outputs.printed)
    print(f"outputs: {out}")
    return out
