"""Table 4.4 over seeds: runs of ``scripts/table_4_4.py`` that differ only in ``--seed``,
summarised per row (mean, standard deviation and range over seeds) and compared in pairs
within each run (OOGNet minus the best combined baseline scored by the same invocation).

    python scripts/table_4_4_seeds.py outputs/t44/seed0 outputs/t44/seed1 outputs/t44/seed2 \
        --out outputs/table_4_4_seeds

Each RUN is a folder written by ``table_4_4.py`` (``table_4_4.csv``, ``settings.json``). The
runs must agree on what makes their rows comparable: profile, input size, training budget
(optimiser steps, epochs, batch, number of training images), initialisation, the association
threshold of 4.7.3, OOGNet's overrides (seed, dataset path and progress bar aside), the
learning rates OOGNet and Faster R-CNN trained at (the config's rate or OOGNet's recipe, or the
rate kept from ``--oognet-lr`` / ``--detector-lr``, whether given alone or chosen on
validation from several: the rate, not how it was found, makes the network), the dataset's
SHA-256 where recorded, and the rows scored; their seeds must differ. Otherwise the script
stops and names the field and the folders. Package versions, CPU and the rendered images'
bytes may differ between runs (a seed fixes a run on one machine only, see the README): the
summary lists them.

A seed changes the train/test split as well as the initialisation, so the paired
difference, not the spread of one row, is what says whether OOGNet is ahead; with a handful
of seeds its 95 % interval (Student's t) is wide. The thesis' values (Table 4.4) stand beside
the means as references.

``--rows KEY ...`` compares only those rows of ``table_4_4.csv`` (for example ``oognet`` when
some runs scored OOGNet alone).

Where runs hold ``true_boxes/grasps_on_true_boxes.csv`` (``scripts/grasps_on_true_boxes.py``:
grasps on the true boxes of the held-out objects, detection taken out), the summary adds the
share grasped correctly per seed for each predictor all those runs probed, and OOGNet minus
each of the others (paired within a run, 95 % t interval).

Writes into ``--out``: ``table_4_4_seeds.md``, ``table_4_4_seeds.csv`` (one line per row),
``table_4_4_seeds.png`` (mAPg per seed and row, the same seed joined across rows) and, with
probed runs, ``table_4_4_seeds_true_boxes.csv`` (one line per predictor) and ``.png`` (the share
grasped correctly per seed and predictor).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hydra.errors import HydraException  # noqa: E402
from scipy import stats  # noqa: E402

from eegnets.config import compose_run_config  # noqa: E402
from oognet.model.grasp_probe import PREDICTORS  # noqa: E402
from oognet.training import atomic_write, atomic_write_text, write_csv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OOGNET = "oognet"
METRICS = ("mapg", "fps", "box_ap50", "top1_grasp")  # columns of table_4_4.csv
# settings.json fields that must be equal for rows of two runs to be compared
SHARED_SETTINGS = ("profile", "optimizer_steps", "epochs", "batch_size", "pretrained",
                   "grasp_score_threshold", "device")
# OOGNet overrides that may differ between the runs of one comparison (the seed is the
# point; the dataset's identity is its hash; progress bars do not change a result)
PER_RUN_KEYS = ("seed", "data.root", "trainer.enable_progress_bar")
OOGNET_LR = "model.optimizer.lr"  # compared as a rate (``oognet_rate``), not as an override
TRUE_BOXES_CSV = Path("true_boxes") / "grasps_on_true_boxes.csv"  # grasps_on_true_boxes.py
OOGNET_PREDICTOR = PREDICTORS[0]  # OOGNet's row in that file


@dataclass(frozen=True)
class Run:
    """One invocation of table_4_4.py: its folder, settings, rows by key and, when probed,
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


def load_run(folder: str | Path, keys: Sequence[str] | None = None) -> Run:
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
    return Run(folder, settings, rows, read_true_boxes(probe) if probe.is_file() else None)


def _comparable_overrides(settings: dict[str, Any]) -> dict[str, str]:
    """OOGNet's Hydra overrides as applied (the last of a key wins), less PER_RUN_KEYS and
    its learning rate (compared on its own, ``oognet_rate``)."""
    applied: dict[str, str] = {}
    for item in settings["oognet_overrides"]:
        key, _, value = item.partition("=")
        applied[key] = value
    return {k: v for k, v in applied.items() if k not in (*PER_RUN_KEYS, OOGNET_LR)}


def _n_train(settings: dict[str, Any]) -> int:
    """Number of training images the run used (after ``data.max_train_images``)."""
    return len(settings.get("train_ids", []))


@dataclass(frozen=True)
class Rate:
    """A learning rate a run trained a network at and how the run came by it."""

    lr: float
    how: str


def _recorded_rate(run: Run, field: str, default: str) -> Rate:
    """The rate of settings.json ``field`` (``select_rate``'s record: ``lr`` kept, ``given``
    the rates tried, ``None`` for ``default``), or ``Run.configured_rate`` without it."""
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


def oognet_rate(run: Run) -> Rate:
    """OOGNet's learning rate: its config's (with ``--override``) or ``--oognet-lr``'s."""
    return _recorded_rate(run, "oognet_lr", "the config's rate")


def detector_rate(run: Run) -> Rate:
    """Faster R-CNN's learning rate: OOGNet's recipe (its config's rate, not the one
    ``--oognet-lr`` kept) or ``--detector-lr``'s."""
    return _recorded_rate(run, "detector_lr", "OOGNet's recipe")


def rate_line(name: str, runs: Sequence[Run],
              rate: Callable[[Run], Rate]) -> str:
    """``name``'s learning rate (equal in all runs) and how each run came by it."""
    rates = [rate(r) for r in runs]
    hows = {x.how for x in rates}
    each = (f"each run: {rates[0].how}" if len(hows) == 1 else
            "; ".join(f"seed {r.seed}: {x.how}" for r, x in zip(runs, rates, strict=True)))
    return f"{name} learning rate: {rates[0].lr:g} in every run ({each})."


def _combined(run: Run) -> bool:
    """Whether the run scored a Faster R-CNN row (any row but OOGNet's)."""
    return any(key != OOGNET for key in run.rows)


def check_comparable(runs: Sequence[Run]) -> None:
    """Stop with the field and folders at fault unless the runs differ only in their seed."""
    if len(runs) < 2:
        raise ValueError("give at least two runs (folders of scripts/table_4_4.py)")
    seeds = [r.seed for r in runs]
    for seed in sorted(set(seeds)):
        same = [str(r.folder) for r in runs if r.seed == seed]
        if len(same) > 1:
            raise ValueError(f"seed {seed} appears in more than one run: {', '.join(same)}")
    first = runs[0]
    checks: list[tuple[str, Any]] = [
        *((f"settings.json field {name!r}", lambda r, n=name: r.settings[n])
          for name in SHARED_SETTINGS),
        ("OOGNet's overrides (settings.json 'oognet_overrides', PER_RUN_KEYS aside)",
         lambda r: _comparable_overrides(r.settings)),
        ("OOGNet's learning rate (settings.json 'oognet_lr')",
         lambda r: oognet_rate(r).lr if OOGNET in r.rows else None),
        ("Faster R-CNN learning rate (settings.json 'detector_lr')",
         lambda r: detector_rate(r).lr if _combined(r) else None),
        ("number of training images (settings.json 'train_ids')",
         lambda r: _n_train(r.settings)),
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


def summarise(runs: Sequence[Run]) -> list[dict[str, Any]]:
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


def paired(runs: Sequence[Run]) -> list[dict[str, Any]]:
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


def probed(runs: Sequence[Run]) -> tuple[list[Run], list[str]]:
    """The runs with a true-box probe, and the predictors that every one of them probed
    (the file's order)."""
    with_probe = [r for r in runs if r.true_boxes is not None]
    if not with_probe:
        return [], []
    names = [p for p in with_probe[0].true_boxes
             if all(p in r.true_boxes for r in with_probe)]
    return with_probe, names


def oognet_leads(runs: Sequence[Run], predictor: str) -> list[float]:
    """Per run, OOGNet's share grasped correctly on the true boxes minus ``predictor``'s
    (points)."""
    return [r.true_boxes[OOGNET_PREDICTOR] - r.true_boxes[predictor] for r in runs]


def summarise_true_boxes(runs: Sequence[Run], predictors: Sequence[str]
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


def _fmt(x: float, digits: int = 1) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def difference_line(what: str, seeds: Sequence[int], diffs: Sequence[float]) -> str:
    """``what`` per seed, its mean and 95 % t interval (two seeds or more), and in how many
    seeds it is positive."""
    each = ", ".join(f"seed {s}: {d:+.1f}" for s, d in zip(seeds, diffs, strict=True))
    interval = ""
    if len(diffs) > 1:
        low, high = t_interval(diffs)
        interval = f", 95 % t-interval [{low:+.1f}, {high:+.1f}]"
    return (f"{what}: {each}; mean {np.mean(diffs):+.1f}{interval}; OOGNet ahead in "
            f"{sum(d > 0 for d in diffs)} of {len(diffs)} seeds.")


def true_boxes_markdown(runs: Sequence[Run]) -> list[str]:
    """The true-box probe's section: correct shares per seed and OOGNet's paired leads."""
    with_probe, names = probed(runs)
    if not with_probe:
        return []
    out = ["", "Grasps on the true boxes (scripts/grasps_on_true_boxes.py; detection taken "
           "out): test objects grasped correctly (%) per seed:", "",
           "| seed | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    out += [f"| {r.seed} | " + " | ".join(f"{r.true_boxes[p]:.1f}" for p in names) + " |"
            for r in with_probe]
    if OOGNET_PREDICTOR in names:
        seeds = [r.seed for r in with_probe]
        out += [""] + [difference_line(f"OOGNet minus {p} on the true boxes (points)", seeds,
                                       oognet_leads(with_probe, p))
                       for p in names if p != OOGNET_PREDICTOR]
    unprobed = [str(r.seed) for r in runs if r.true_boxes is None]
    if unprobed:
        out += ["", f"Not probed on the true boxes: seed(s) {', '.join(unprobed)}."]
    return out


def markdown(runs: Sequence[Run], lines: Sequence[dict[str, Any]],
             pairs: Sequence[dict[str, Any]]) -> str:
    """The summary, the per-seed mAPg and the paired comparison as Markdown."""
    s = runs[0].settings
    overrides = " ".join(f"{k}={v}" for k, v in _comparable_overrides(s).items())
    out = [f"# Table 4.4 over {len(runs)} seeds\n",
           f"Runs: {', '.join(f'{r.folder} (seed {r.seed})' for r in runs)}. Profile "
           f"{s['profile']}, {s['optimizer_steps']} optimiser steps, {_n_train(s)} training "
           f"images; OOGNet overrides: {overrides or 'none'}. "
           "Mean (sample sd) [min, max] over seeds; thesis values from its Table 4.4.\n",
           "| Algorithm | mAPg (%) | thesis mAPg (%) | fps | thesis fps | box AP50 (%) "
           "| top-1 grasp (%) |", "|---|---|---|---|---|---|---|"]
    for ln in lines:
        cells = [f"{_fmt(ln[f'{m}_mean'])} ({_fmt(ln[f'{m}_sd'])}) "
                 f"[{_fmt(ln[f'{m}_min'])}, {_fmt(ln[f'{m}_max'])}]" for m in METRICS]
        out.append(f"| {ln['algorithm']} | {cells[0]} | {ln['thesis_mapg']:.1f} | {cells[1]} "
                   f"| {ln['thesis_fps']:.1f} | {cells[2]} | {cells[3]} |")
    keys = list(runs[0].rows)
    out += ["", "mAPg (%) per seed:", "",
            "| seed | " + " | ".join(runs[0].rows[k]["algorithm"] for k in keys) + " |",
            "|---|" + "---|" * len(keys)]
    out += [f"| {r.seed} | " + " | ".join(f"{r.rows[k]['mapg']:.1f}" for k in keys) + " |"
            for r in runs]
    if pairs:
        out += ["", difference_line("OOGNet minus the best baseline of the same run (mAPg "
                                    "points)", [p["seed"] for p in pairs],
                                    [p["difference"] for p in pairs])]
    out += true_boxes_markdown(runs)
    out += ["", *([rate_line("OOGNet", runs, oognet_rate)] if OOGNET in runs[0].rows else []),
            *([rate_line("Faster R-CNN", runs, detector_rate)] if _combined(runs[0]) else [])]
    loaded = [f"seed {r.seed}: {', '.join(v['algorithm'] for v in r.rows.values() if v['loaded'])}"
              for r in runs if any(v["loaded"] for v in r.rows.values())]
    if loaded:
        out += ["", "Loaded from the run's --checkpoint-dir instead of trained by it (trained "
                f"by an earlier invocation): {'; '.join(loaded)}."]
    versions = {json.dumps(r.settings.get("versions"), sort_keys=True) for r in runs}
    machines = {str(r.settings.get("machine")) for r in runs}
    same = "the same in every run" if len(versions) == 1 else "differ between runs"
    out += ["", f"Package versions of the scoring invocations: {same}; CPU: "
            f"{', '.join(sorted(machines))}; {images_line(runs)}", ""]
    return "\n".join(out)


def images_line(runs: Sequence[Run]) -> str:
    """Whether the runs saw the same image bytes (settings.json 'images_sha256'; the same
    annotations can come with different renders on different CPUs), per seed when not."""
    hashes = {r.seed: r.settings.get("images_sha256") for r in runs}
    if set(hashes.values()) == {None}:
        return "rendered images (SHA-256): not recorded."
    if len(set(hashes.values())) == 1:
        return "rendered images (SHA-256): the same in every run."
    listed = ", ".join(f"seed {s}: {h[:8] if h else 'not recorded'}"
                       for s, h in sorted(hashes.items()))
    return f"rendered images (SHA-256) differ between runs: {listed}."


def seed_plot(path: Path, labels: Sequence[str], values: dict[int, Sequence[float]],
              ylabel: str, title: str) -> None:
    """One value per seed and label (dots; a line joins one seed's labels), the mean over
    seeds as a bar; ``values`` maps a seed to its values in the order of ``labels``."""
    fig, ax = plt.subplots(figsize=(1.8 + 1.9 * len(labels), 4.2))
    x = np.arange(len(labels))
    ax.bar(x, np.mean(list(values.values()), axis=0), width=0.5, color="0.85",
           label="mean over seeds")
    for seed, ys in values.items():
        ax.plot(x, ys, "o-", lw=1, label=f"seed {seed}")
    ax.set_xticks(x, [name.replace(" + ", "\n+ ").replace(" (its", "\n(its") for name in labels],
                  fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write(path, lambda p: p.write_bytes(buf.getvalue()))


def plot(runs: Sequence[Run], path: Path) -> None:
    """mAPg per seed and row."""
    keys = list(runs[0].rows)
    thesis = ", ".join(f"{runs[0].rows[k]['thesis_mapg']:.1f}" for k in keys)
    seed_plot(path, [runs[0].rows[k]["algorithm"] for k in keys],
              {r.seed: [r.rows[k]["mapg"] for k in keys] for r in runs}, "test mAPg (%)",
              f"Table 4.4 over seeds (thesis, GPU + ImageNet: {thesis} %)")


def main(argv: Sequence[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="output folders of scripts/table_4_4.py")
    parser.add_argument("--out", type=Path, default=ROOT / "outputs" / "table_4_4_seeds")
    parser.add_argument("--rows", nargs="+", metavar="KEY",
                        help="compare only these rows (table_4_4.csv 'key'), e.g. oognet")
    args = parser.parse_args(argv)
    runs = sorted((load_run(f, args.rows) for f in args.runs), key=lambda r: r.seed)
    check_comparable(runs)
    lines, pairs = summarise(runs), paired(runs)
    text = markdown(runs, lines, pairs)
    print(text)
    write_csv(args.out / "table_4_4_seeds.csv", lines)
    atomic_write_text(args.out / "table_4_4_seeds.md", text)
    plot(runs, args.out / "table_4_4_seeds.png")
    with_probe, names = probed(runs)
    if with_probe:
        write_csv(args.out / "table_4_4_seeds_true_boxes.csv",
                  summarise_true_boxes(with_probe, names))
        seed_plot(args.out / "table_4_4_seeds_true_boxes.png", names,
                  {r.seed: [r.true_boxes[p] for p in names] for r in with_probe},
                  "test objects grasped correctly on their true boxes (%)",
                  "Grasps on the true boxes over seeds (detection taken out)")
    print(f"outputs: {args.out}")
    return text


if __name__ == "__main__":
    main()
