"""Machinery shared by the scripts that reproduce the thesis' classifier tables (2.4, 2.5,
2.10-2.13, 4.1, 4.3): rows that are scikit-learn pipelines or ``train.py`` experiments, run
on one data description with one protocol (within subject, or leave one subject out),
summarised next to the thesis' values."""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from sklearn.base import BaseEstimator

from bcirun.cli import script_parser
from bcirun.config import compose_run_config
from bcirun.progress import progress_bar
from bcirun.tables import markdown_table
from eegnets.epochs import Paradigm, SubjectEpochs, evaluation_units, load_subject_epochs
from eegnets.evaluation import evaluate_estimator
from eegnets.reference import braindecode_net, riemann
from eegnets.small_data import align_epochs
from eegnets.splits import PROTOCOLS, held_out_units, resolve_protocol, resolve_runs
from eegnets.stats import friedman_test
from eegnets.training import run_experiment

METRICS = ("ca", "tpr", "fpr", "kappa")


@dataclass(frozen=True)
class Row:
    """A table row: a pipeline factory ``make(epochs)`` or a train.py ``experiment``; the
    thesis' values by metric name; rows with neither are reported as "not run". ``align``
    (a ``model.align`` method of ``eegnets.small_data``) aligns the epochs of a ``make`` row
    per session before its folds, as ``model.align`` does for an experiment row."""

    signal: str
    name: str
    thesis: dict[str, float]
    make: Callable[[SubjectEpochs], BaseEstimator] | None = None
    experiment: str | None = None
    align: str | None = None

    @property
    def runnable(self) -> bool:
        return self.make is not None or self.experiment is not None


# public decoders run beside the thesis' rows: (signal, row, package, factory)
REFERENCE_DECODERS = (
    ("MI", "Riemann (pyRiemann, reference)", "pyriemann", riemann("MI")),
    ("MI", "ShallowFBCSPNet (braindecode, reference)", "braindecode",
     braindecode_net("ShallowFBCSPNet", "MI")),
    ("P300", "Riemann (pyRiemann, reference)", "pyriemann", riemann("P300")),
    ("P300", "EEGNet (braindecode, reference)", "braindecode", braindecode_net("EEGNet", "P300")),
)


def reference_rows(signals: Sequence[str]) -> tuple[tuple[Row, ...], list[str]]:
    """The reference rows of ``signals``; a row whose optional package is not installed has
    no factory (printed as "not run") and a note saying so."""
    rows, notes = [], []
    for signal, name, package, make in REFERENCE_DECODERS:
        if signal not in signals:
            continue
        installed = importlib.util.find_spec(package) is not None
        rows.append(Row(signal, name, {}, make=make if installed else None))
        if not installed:
            notes.append(f"{signal} {name}: skipped, {package} is not installed "
                         "(pip install -e '.[reference]')")
    return tuple(rows), notes


def table_parser(doc: str | None, signals: Sequence[str], out: str
                 ) -> argparse.ArgumentParser:
    """Command-line options shared by the table scripts: :func:`bcirun.cli.script_parser`'s
    ``--out`` and ``--seed``, then subjects, runs, protocol, signals, data choice per signal
    and Hydra overrides."""
    ap = script_parser(doc, out)
    ap.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--protocol", choices=PROTOCOLS, help="evaluation protocol (default: the "
                    "data description's data.split.protocol); loso: leave one subject out, "
                    "--runs seeds per held-out subject")
    ap.add_argument("--signals", nargs="+", default=list(signals), choices=list(signals))
    ap.add_argument("--data", nargs="*", default=[], help="SIGNAL=data_config, e.g. "
                    "MI=physionet_mi (the synthetic default's own overrides are then dropped)")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    return ap


def signal_overrides(args: argparse.Namespace, signal: str,
                     defaults: Mapping[str, tuple[str, Sequence[str]]]) -> list[str]:
    """Hydra overrides for ``signal``: its default data description and overrides, or the
    ``--data SIGNAL=config`` choice, then subjects, runs, ``--protocol`` and ``--override``."""
    chosen = dict(item.split("=", 1) for item in args.data)
    data, extra = (chosen[signal], ()) if signal in chosen else defaults[signal]
    protocol = [f"data.split.protocol={args.protocol}"] if args.protocol else []
    return [f"data={data}", f"runs={args.runs}",
            f"data.subjects=[{','.join(map(str, args.subjects))}]", *extra, *protocol,
            *args.override]


def run_rows(rows: Sequence[Row], overrides: list[str], subjects: Sequence[int],
             runs: int | None, seed: int, out: Path) -> list[dict]:
    """Every runnable row on the data and protocol of ``overrides``; one dict per subject
    (the held-out one under ``loso``) x run with the row's ``signal`` and ``classifier`` name
    added. ``runs`` ``None``: one run per held-out unit."""
    cfg = compose_run_config(overrides, out)
    source, paradigm = instantiate(cfg.data.source), Paradigm.from_config(cfg.data.paradigm)
    split = cfg.data.split
    units = evaluation_units([load_subject_epochs(source, s, paradigm)
                              for s in progress_bar(subjects, desc="data")], split.protocol)
    results = []
    for row in progress_bar([r for r in rows if r.runnable], desc="rows"):
        if row.make is not None:
            runs_ = []
            for e in units:  # the same unit checks and run count as train.py's rows
                e = align_epochs(e, row.align)
                protocol = resolve_protocol(e, split.protocol, split.n_folds,
                                            split.get("on_missing_class", "error"), seed)
                n_runs = resolve_runs(runs, held_out_units(e, protocol, split.n_folds),
                                      e.subject)
                runs_ += evaluate_estimator(row.make, e, protocol, n_runs, split.n_folds, seed)
        else:
            run_dir = out / row.experiment
            row_cfg = compose_run_config([f"experiment={row.experiment}", *overrides,
                                          f"seed={seed}"], run_dir)
            runs_ = [{k: v for k, v in r.items() if k != "confusion"}
                     for r in run_experiment(row_cfg, run_dir).rows]
        results += [{"signal": row.signal, "classifier": row.name, **r} for r in runs_]
    return results


def subject_means(results: Sequence[dict], signal: str, names: Sequence[str],
                  key: str) -> np.ndarray:
    """(subjects, classifiers) mean over runs of ``key``."""
    subjects = sorted({r["subject"] for r in results if r["signal"] == signal})
    return np.array([[np.mean([r[key] for r in results if r["signal"] == signal
                               and r["classifier"] == n and r["subject"] == s])
                      for n in names] for s in subjects])


def comparison_table(rows: Sequence[Row], results: Sequence[dict],
                     metrics: Sequence[str] = METRICS) -> tuple[list[dict], str]:
    """One line per row: the mean over subjects of per-subject means (CA with ± std across
    subjects; times in seconds with 4 decimals) next to the thesis' values. Returns CSV rows
    and Markdown."""
    header = ["signal", "classifier", *metrics, f"thesis {metrics[0]}", *metrics[1:]]
    lines, table = [], []
    for row in rows:
        ref = [f"{row.thesis[m]:g}" if m in row.thesis else "–" for m in metrics]
        if not any(r["classifier"] == row.name and r["signal"] == row.signal for r in results):
            lines.append([row.signal, row.name, "not run", *[""] * (len(metrics) - 1), *ref])
            continue
        means = {m: subject_means(results, row.signal, [row.name], m)[:, 0] for m in metrics}
        cells = [f"{means[m].mean():.{4 if m.endswith('_s') else 2}f}"
                 + (f" (±{means[m].std():.2f})" if m == "ca" else "") for m in metrics]
        lines.append([row.signal, row.name, *cells, *ref])
        table.append({"signal": row.signal, "classifier": row.name,
                      **{m: float(means[m].mean()) for m in metrics},
                      "ca_std_subjects": float(means["ca"].std()) if "ca" in means else "",
                      **{f"thesis_{m}": row.thesis.get(m, "") for m in metrics}})
    return table, markdown_table(header, lines) + "\n"


def friedman_table(results: Sequence[dict], signals: Sequence[str],
                   thesis: dict[tuple[str, str], str], keys: Sequence[str] = ("ca", "kappa")
                   ) -> str:
    """Friedman tests (eq. 2.34 / 4.17) over subjects for each signal and metric, Markdown,
    with the rank sums and the thesis' statistic / critical value beside ours."""
    header = ["signal", "parameter", "classifiers (rank sum)", "χ²_F", "critical (df)", "H0",
              "thesis χ²_F / critical"]
    lines = []
    for signal in signals:
        names = sorted({r["classifier"] for r in results if r["signal"] == signal})
        n_subjects = len({r["subject"] for r in results if r["signal"] == signal})
        if len(names) < 2 or n_subjects < 2:
            continue
        for key in keys:
            f = friedman_test(subject_means(results, signal, names, key))
            ranks = ", ".join(f"{n} ({s:g})" for n, s in zip(names, f.rank_sums, strict=True))
            lines.append([signal, key, ranks, f"{f.chi2_f:.2f}", f"{f.critical:.2f} ({f.dof})",
                          "rejected" if f.rejected else "accepted",
                          thesis.get((signal, key), "–")])
    return markdown_table(header, lines) + "\n"
