"""Table 4.4 over seeds: runs of :func:`oognet.evaluation.table_4_4.table_4_4` that differ
only in their seed, read back from their folders, checked to be comparable and summarised per
row (mean, sample sd and range over seeds) and in pairs within each run (OOGNet minus the
best combined baseline scored by the same invocation).

The runs must agree on what makes their rows comparable: profile, input size, training budget
(optimiser steps, epochs, batch, number of training images), initialisation, the association
threshold of 4.7.3, OOGNet's overrides (seed, dataset path and progress bar aside), the
learning rates OOGNet and Faster R-CNN trained at (the rate, not how it was found, makes the
network), the dataset's SHA-256 where recorded, and the rows scored; their seeds must differ.
Package versions, CPU and the rendered images' bytes may differ (the summary lists them).

A seed changes the train/test split as well as the initialisation, so the paired difference,
not the spread of one row, says whether OOGNet is ahead; with a handful of seeds its 95 %
interval (Student's t) is wide. Runs that hold ``true_boxes/grasps_on_true_boxes.csv``
(:mod:`oognet.evaluation.true_boxes`) add the share grasped correctly on the true boxes per
seed and predictor, and OOGNet's paired lead over each other predictor.
"""

from __future__ import annotations

import csv
import json
import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from hydra.errors import HydraException
from scipy import stats

from bcirun.config import compose_run_config
from oognet.model.grasp_probe import PREDICTORS

OOGNET = "oognet"
METRICS = ("mapg", "fps", "box_ap50", "top1_grasp")  # columns of table_4_4.csv
# settings.json fields that must be equal for rows of two runs to be compared
SHARED_SETTINGS = ("profile", "optimizer_steps", "epochs", "batch_size", "pretrained",
                   "grasp_score_threshold", "device")
# OOGNet overrides that may differ between the runs of one comparison (the seed is the
# point; the dataset's identity is its hash; progress bars do not change a result)
PER_RUN_KEYS = ("seed", "data.root", "trainer.enable_progress_bar")
OOGNET_LR = "model.optimizer.lr"  # compared as a rate (``oognet_rate``), not as an override
TRUE_BOXES_CSV = Path("true_boxes") / "grasps_on_true_boxes.csv"
OOGNET_PREDICTOR = PREDICTORS[0]  # OOGNet's row in that file


@dataclass(frozen=True)
class RunRecord:
    """One run of Table 4.4 read back: its folder, settings, rows by key and, when probed,
    the true-box probe's share of objects grasped correctly (%) by predictor."""

    folder: Path
    settings: dict[str, Any]
    rows: dict[str, dict[str, Any]]
    true_boxes: dict[str, float] | None = None

    @property
    def seed(self) -> int:
        return int(self.settings["seed"])

    @cached_property
    def configured_rate(self) -> float:
        """OOGNet's learning rate from its experiment config and the run's overrides, composed
        (once per run) from this checkout's ``configs/``: the rate of records written before
        ``oognet_lr`` and ``detector_lr`` were (Faster R-CNN then always trained at OOGNet's
        recipe)."""
        overrides = [o for o in self.settings["oognet_overrides"]
                     if o.partition("=")[0].lstrip("+") not in PER_RUN_KEYS]
        with tempfile.TemporaryDirectory() as tmp:
            try:
                return float(compose_run_config(overrides, tmp).model.optimizer.lr)
            except HydraException as err:
                raise ValueError(f"{self.folder / 'settings.json'}: 'oognet_overrides' "
                                 f"{overrides} do not compose with this checkout's configs/ "
                                 f"({err})") from err


def _float(value: str, where: str) -> float:
    try:
        return float(value)
    except ValueError as err:
        raise ValueError(f"{where}: {value!r} is not a number") from err


def read_true_boxes(path: Path) -> dict[str, float]:
    """``correct_pct`` by predictor from a ``grasps_on_true_boxes.csv``; errors name the file,
    line and column."""
    with path.open(newline="") as f:
        lines = list(csv.DictReader(f))
    if not lines:
        raise ValueError(f"{path}: no rows")
    shares = {}
    for i, line in enumerate(lines, start=2):
        for c in ("predictor", "correct_pct"):
            if not line.get(c):
                raise KeyError(f"{path}, line {i}: column {c!r} missing or empty")
        shares[line["predictor"]] = _float(line["correct_pct"],
                                           f"{path}, line {i}, column 'correct_pct'")
    return shares


def load_run(folder: str | Path, keys: Sequence[str] | None = None) -> RunRecord:
    """Read ``table_4_4.csv``, ``settings.json`` and, if there, the true-box probe of one run,
    keeping only the rows ``keys`` when given; errors name file and field."""
    folder = Path(folder)
    table, settings_path = folder / "table_4_4.csv", folder / "settings.json"
    for path in (table, settings_path):
        if not path.is_file():
            raise FileNotFoundError(f"{path}: missing; is {folder} an output folder of "
                                    f"scripts/table_4_4.py?")
    try:
        settings = json.loads(settings_path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{settings_path}: not valid JSON ({err})") from err
    for name in ("seed", *SHARED_SETTINGS, "oognet_overrides"):
        if name not in settings:
            raise KeyError(f"{settings_path}: field {name!r} is missing")
    with table.open(newline="") as f:
        lines = list(csv.DictReader(f))
    if not lines:
        raise ValueError(f"{table}: no rows")
    rows: dict[str, dict[str, Any]] = {}
    for i, line in enumerate(lines, start=2):
        missing = [c for c in ("key", "algorithm", "input_size", "thesis_mapg", "thesis_fps",
                               *METRICS) if not line.get(c)]
        if missing:
            raise KeyError(f"{table}, line {i}: column(s) {', '.join(missing)} missing or empty")
        row: dict[str, Any] = {"algorithm": line["algorithm"], "key": line["key"],
                               "loaded": line.get("loaded") == "True"}
        for c in ("input_size", "thesis_mapg", "thesis_fps", *METRICS):
            row[c] = _float(line[c], f"{table}, line {i}, column {c!r}")
        rows[line["key"]] = row
    if keys:
        missing = [k for k in keys if k not in rows]
        if missing:
            raise KeyError(f"{table}: no row {', '.join(map(repr, missing))} (its rows: "
                           f"{', '.join(rows)})")
        rows = {k: rows[k] for k in keys}
    probe = folder / TRUE_BOXES_CSV
    return RunRecord(folder, settings, rows, read_true_boxes(probe) if probe.is_file() else None)


def comparable_overrides(settings: dict[str, Any]) -> dict[str, str]:
    """OOGNet's Hydra overrides as applied (the last of a key wins), less PER_RUN_KEYS and
    its learning rate (compared on its own, ``oognet_rate``)."""
    applied: dict[str, str] = {}
    for item in settings["oognet_overrides"]:
        key, _, value = item.partition("=")
        applied[key] = value
    return {k: v for k, v in applied.items() if k not in (*PER_RUN_KEYS, OOGNET_LR)}


def n_train(settings: dict[str, Any]) -> int:
    """Number of training images the run used (after ``data.max_train_images``)."""
    return len(settings.get("train_ids", []))


@dataclass(frozen=True)
class Rate:
    """A learning rate a run trained a network at and how the run came by it."""

    lr: float
    how: str


def _recorded_rate(run: RunRecord, field: str, default: str) -> Rate:
    """The rate of settings.json ``field`` (``select_rate``'s record: ``lr`` kept, ``given``
    the rates tried, ``None`` for ``default``), or ``RunRecord.configured_rate`` without it."""
    record = run.settings.get(field)
    if not record:
        return Rate(run.configured_rate, f"{default} read from configs/, as the record "
                                         f"predates settings.json {field!r}")
    given = record.get("given")
    if not given:
        how = default
    elif len(given) == 1:
        how = "given"
    else:
        how = f"kept on validation from {', '.join(f'{g:g}' for g in given)}"
    return Rate(float(record["lr"]), how)


def oognet_rate(run: RunRecord) -> Rate:
    """OOGNet's learning rate: its config's (with ``--override``) or ``--oognet-lr``'s."""
    return _recorded_rate(run, "oognet_lr", "the config's rate")


def detector_rate(run: RunRecord) -> Rate:
    """Faster R-CNN's learning rate: OOGNet's recipe (its config's rate, not the one
    ``--oognet-lr`` kept) or ``--detector-lr``'s."""
    return _recorded_rate(run, "detector_lr", "OOGNet's recipe")


def combined(run: RunRecord) -> bool:
    """Whether the run scored a Faster R-CNN row (any row but OOGNet's)."""
    return any(key != OOGNET for key in run.rows)


def check_comparable(runs: Sequence[RunRecord]) -> None:
    """Stop with the field and folders at fault unless the runs differ only in their seed."""
    if len(runs) < 2:
        raise ValueError("give at least two runs (folders of scripts/table_4_4.py)")
    seeds = [r.seed for r in runs]
    for seed in sorted(set(seeds)):
        same = [str(r.folder) for r in runs if r.seed == seed]
        if len(same) > 1:
            raise ValueError(f"seed {seed} appears in more than one run: {', '.join(same)}")
    first = runs[0]
    checks: list[tuple[str, Callable[[RunRecord], Any]]] = [
        *((f"settings.json field {name!r}", lambda r, n=name: r.settings[n])
          for name in SHARED_SETTINGS),
        ("OOGNet's overrides (settings.json 'oognet_overrides', PER_RUN_KEYS aside)",
         lambda r: comparable_overrides(r.settings)),
        ("OOGNet's learning rate (settings.json 'oognet_lr')",
         lambda r: oognet_rate(r).lr if OOGNET in r.rows else None),
        ("Faster R-CNN learning rate (settings.json 'detector_lr')",
         lambda r: detector_rate(r).lr if combined(r) else None),
        ("number of training images (settings.json 'train_ids')",
         lambda r: n_train(r.settings)),
        ("rows scored (table_4_4.csv 'key')", lambda r: sorted(r.rows)),
        ("input size (table_4_4.csv 'input_size')",
         lambda r: sorted({row["input_size"] for row in r.rows.values()})),
    ]
    for what, value in checks:
        for other in runs[1:]:
            if value(other) != value(first):
                raise ValueError(f"{what} differs: {value(first)!r} in {first.folder}, "
                                 f"{value(other)!r} in {other.folder}")
    hashes = {str(r.folder): r.settings.get("dataset_sha256") for r in runs}
    recorded = {h for h in hashes.values() if h}
    if len(recorded) > 1:
        listed = ", ".join(f"{k}: {v}" for k, v in hashes.items())
        raise ValueError(f"the runs scored different datasets (settings.json "
                         f"'dataset_sha256'): {listed}")


def describe(values: Sequence[float]) -> dict[str, float]:
    """Mean, sample standard deviation (ddof 1; nan for one value), min and max."""
    a = np.asarray(values, dtype=float)
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else math.nan,
            "min": float(a.min()), "max": float(a.max())}


def t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Two-sided Student-t confidence interval of the mean of ``values`` (n >= 2); the mean
    itself when the values are all equal (no spread to scale the t quantile by)."""
    a = np.asarray(values, dtype=float)
    if np.all(a == a[0]):
        return float(a[0]), float(a[0])
    low, high = stats.t.interval(level, a.size - 1, loc=a.mean(), scale=stats.sem(a))
    return float(low), float(high)


def summarise(runs: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """One line per row of Table 4.4: its statistics over the runs' seeds."""
    lines = []
    for key, row in runs[0].rows.items():
        line: dict[str, Any] = {"algorithm": row["algorithm"], "key": key,
                                "seeds": " ".join(str(r.seed) for r in runs), "n": len(runs),
                                "thesis_mapg": row["thesis_mapg"],
                                "thesis_fps": row["thesis_fps"]}
        for metric in METRICS:
            for stat, value in describe([r.rows[key][metric] for r in runs]).items():
                line[f"{metric}_{stat}"] = value
        lines.append(line)
    return lines


def paired(runs: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """Per run: OOGNet's mAPg minus the best other row's (points). Empty without both."""
    out = []
    for r in runs:
        others = {k: v for k, v in r.rows.items() if k != OOGNET}
        if OOGNET not in r.rows or not others:
            return []
        best = max(others, key=lambda k: others[k]["mapg"])
        out.append({"seed": r.seed, "folder": str(r.folder), "oognet": r.rows[OOGNET]["mapg"],
                    "best_baseline": best, "baseline": others[best]["mapg"],
                    "difference": r.rows[OOGNET]["mapg"] - others[best]["mapg"]})
    return out


def probed(runs: Sequence[RunRecord]) -> tuple[list[RunRecord], list[str]]:
    """The runs with a true-box probe, and the predictors that every one of them probed
    (the file's order)."""
    with_probe = [r for r in runs if r.true_boxes is not None]
    if not with_probe:
        return [], []
    names = [p for p in with_probe[0].true_boxes
             if all(p in r.true_boxes for r in with_probe)]
    return with_probe, names


def oognet_leads(runs: Sequence[RunRecord], predictor: str) -> list[float]:
    """Per run, OOGNet's share grasped correctly on the true boxes minus ``predictor``'s
    (points)."""
    return [r.true_boxes[OOGNET_PREDICTOR] - r.true_boxes[predictor] for r in runs]


def summarise_true_boxes(runs: Sequence[RunRecord], predictors: Sequence[str]
                         ) -> list[dict[str, Any]]:
    """One line per predictor: its share grasped correctly over the seeds and, for the
    predictors other than OOGNet, OOGNet's paired lead over it (points, 95 % t interval)."""
    lines = []
    for name in predictors:
        line: dict[str, Any] = {"predictor": name, "seeds": " ".join(str(r.seed) for r in runs),
                                "n": len(runs)}
        values = [r.true_boxes[name] for r in runs]
        line.update({f"correct_pct_{k}": v for k, v in describe(values).items()})
        lead = low = high = math.nan  # OOGNet's own line, or no OOGNet probed
        if name != OOGNET_PREDICTOR and OOGNET_PREDICTOR in predictors:
            leads = oognet_leads(runs, name)
            lead = float(np.mean(leads))
            if len(leads) > 1:
                low, high = t_interval(leads)
        line.update({"oognet_lead_mean": lead, "oognet_lead_low": low, "oognet_lead_high": high})
        lines.append(line)
    return lines


@dataclass
class SeedComparison:
    """Runs of one comparison, sorted by seed, and their summaries: one line per row of the
    table, OOGNet's paired differences, and, for the probed runs, one line per predictor."""

    runs: list[RunRecord]
    lines: list[dict[str, Any]]
    pairs: list[dict[str, Any]]
    probed: list[RunRecord]
    predictors: list[str]
    true_box_lines: list[dict[str, Any]]


def compare_seeds(folders: Sequence[str | Path], keys: Sequence[str] | None = None
                  ) -> SeedComparison:
    """Read the runs in ``folders`` (only rows ``keys`` when given), check that they differ
    only in their seed (else ``ValueError`` naming field and folder) and summarise them."""
    runs = sorted((load_run(f, keys) for f in folders), key=lambda r: r.seed)
    check_comparable(runs)
    with_probe, names = probed(runs)
    return SeedComparison(runs, summarise(runs), paired(runs), with_probe, names,
                          summarise_true_boxes(with_probe, names) if with_probe else [])
