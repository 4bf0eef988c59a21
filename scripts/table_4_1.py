"""Thesis Table 4.1 (comparison of EEG classifiers) and Table 4.3 (Friedman tests) from real
runs: every row is trained and tested within subject on the chosen data, and printed beside
the thesis' value.

    python scripts/table_4_1.py                                  # synthetic, 10 subjects x 5
    python scripts/table_4_1.py --subjects 1 2 3 --runs 2        # quicker
    python scripts/table_4_1.py --mi-data physionet_mi --p300-data none \\
        --override data.root=/data/eegmmidb                      # a real MI dataset

Rows are scikit-learn pipelines (features + classifier, ``eegnets.evaluation``) or CNN
experiments of ``train.py`` (``eegnets.training``), both on the same subjects, split
protocol and runs. Rows whose method is not implemented yet are printed with the thesis'
value and "not run". Writes ``table_4_1.csv``, ``table_4_1.md``, ``table_4_3.md`` and the
per-run ``rows.csv`` into --out.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from sklearn.base import BaseEstimator
from sklearn.pipeline import make_pipeline
from tqdm.auto import tqdm

from eegnets.classifiers import make_classifier
from eegnets.config import compose_run_config
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.evaluation import evaluate_estimator
from eegnets.features.samples import DecimatedSamples
from eegnets.io import atomic_write_text
from eegnets.projections import LogVariance, OneVsRestCSP
from eegnets.reporting import write_csv
from eegnets.stats import friedman_test
from eegnets.training import run_experiment

METRICS = ("ca", "tpr", "fpr", "kappa")


@dataclass(frozen=True)
class Row:
    """One row of Table 4.1: a sklearn pipeline factory or a train.py experiment name."""

    signal: str
    name: str
    thesis: tuple[float, float, float, float]   # CA (%), TPR, FPR, kappa
    make: Callable[[], BaseEstimator] | None = None
    experiment: str | None = None


def _csp(name: str, **params) -> Callable[[], BaseEstimator]:
    """One-vs-rest CSP log-variance features (eqs. 4.1, 2.30) + a registry classifier."""
    return lambda: make_pipeline(OneVsRestCSP(n_filters=2), LogVariance(),
                                 make_classifier(name, **params))


def _samples(name: str, **params) -> Callable[[], BaseEstimator]:
    """Decimated 1-10 Hz samples of Fz/Cz/Pz + a registry classifier."""
    return lambda: make_pipeline(DecimatedSamples(step=5), make_classifier(name, **params))


ROWS = (
    Row("MI", "LSVM", (85.80, 0.85, 0.07, 0.83), make=_csp("lsvm")),
    Row("MI", "KSVM-RBF", (87.55, 0.86, 0.06, 0.86), make=_csp("rbf_svm")),
    Row("MI", "IT2FS", (90.54, 0.88, 0.06, 0.88), make=_csp("it2fs")),
    Row("MI", "GT2FS", (90.65, 0.89, 0.04, 0.87), make=_csp("gt2fs")),
    Row("MI", "BPNN", (89.82, 0.86, 0.08, 0.82), make=_csp("mlp")),
    Row("MI", "CNN", (92.26, 0.92, 0.04, 0.89), experiment="mi_cnn"),
    Row("MI", "STFT + CNN", (94.32, 0.94, 0.05, 0.90)),
    Row("MI", "DWT + CNN", (94.75, 0.95, 0.04, 0.90)),
    Row("MI", "CSP + CNN", (95.58, 0.96, 0.05, 0.91), experiment="mi_csp_cnn"),
    Row("P300", "SWLDA", (90.23, 0.84, 0.07, 0.83), make=_samples("swlda", scale=False)),
    Row("P300", "LSVM", (90.81, 0.86, 0.05, 0.86), make=_samples("lsvm",
                                                                 class_weight="balanced")),
    Row("P300", "KSVM-RBF", (92.56, 0.90, 0.05, 0.88), make=_samples("rbf_svm",
                                                                     class_weight="balanced")),
    Row("P300", "BPNN", (89.80, 0.84, 0.04, 0.86), make=_samples("mlp")),
    Row("P300", "CNN", (93.95, 0.90, 0.04, 0.90), experiment="p300_cnn"),
    Row("P300", "ICA + CNN", (95.12, 0.91, 0.04, 0.90), experiment="p300_ica_cnn"),
    Row("P300", "MRMR + CNN", (94.05, 0.90, 0.03, 0.89)),
    Row("P300", "PCA + CNN", (96.30, 0.91, 0.03, 0.90), experiment="p300_pca_cnn"),
)


def _run_rows(signal: str, data: str, args: argparse.Namespace) -> list[dict]:
    """Every implemented row of ``signal`` on ``data``: per-run result dicts."""
    overrides = [f"data={data}", f"runs={args.runs}",
                 f"data.subjects=[{','.join(map(str, args.subjects))}]", *args.override]
    rows = [r for r in ROWS if r.signal == signal and (r.make or r.experiment)
            and (not args.rows or r.name in args.rows)]
    out = []
    cfg = compose_run_config(overrides, args.out / signal)
    source, paradigm = instantiate(cfg.data.source), Paradigm.from_config(cfg.data.paradigm)
    epochs = [load_subject_epochs(source, s, paradigm) for s in tqdm(args.subjects,
                                                                      desc=f"{signal} data")]
    for row in tqdm(rows, desc=f"{signal} rows"):
        if row.make is not None:
            runs = [r for e in epochs for r in evaluate_estimator(
                row.make, e, cfg.data.split.protocol, args.runs, cfg.data.split.n_folds,
                args.seed)]
        else:
            run_dir = args.out / signal / row.experiment
            cfg_row = compose_run_config([f"experiment={row.experiment}", *overrides,
                                          f"seed={args.seed}"], run_dir)
            runs = run_experiment(cfg_row, run_dir).rows
        out += [{"signal": signal, "classifier": row.name, **r} for r in runs]
    return out


def _subject_means(results: list[dict], signal: str, names: list[str], key: str
                   ) -> np.ndarray:
    subjects = sorted({r["subject"] for r in results})
    return np.array([[np.mean([r[key] for r in results if r["signal"] == signal
                               and r["classifier"] == n and r["subject"] == s])
                      for n in names] for s in subjects])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", type=int, nargs="+", default=list(range(1, 11)))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mi-data", default="synthetic_mi", help="data config, or 'none'")
    ap.add_argument("--p300-data", default="synthetic_p300", help="data config, or 'none'")
    ap.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides")
    ap.add_argument("--rows", nargs="*", default=[], help="only these classifier names")
    ap.add_argument("--out", type=Path, default=Path("outputs/table_4_1"))
    args = ap.parse_args()

    results: list[dict] = []
    for signal, data in (("MI", args.mi_data), ("P300", args.p300_data)):
        if data != "none":
            results += _run_rows(signal, data, args)
    results = [{k: v for k, v in r.items() if k != "confusion"} for r in results]
    write_csv(args.out / "rows.csv", results)

    table, lines = [], ["| signal | classifier | CA (%) | TPR | FPR | κ | thesis CA / TPR / "
                        "FPR / κ |", "|---|---|---|---|---|---|---|"]
    for row in ROWS:
        mine = [r for r in results if r["signal"] == row.signal and r["classifier"] == row.name]
        ref = " / ".join(f"{v:g}" for v in row.thesis)
        if not mine:
            lines.append(f"| {row.signal} | {row.name} | not run | | | | {ref} |")
            continue
        subj = _subject_means(results, row.signal, [row.name], "ca")[:, 0]
        means = {k: float(np.mean(_subject_means(results, row.signal, [row.name], k)))
                 for k in METRICS}
        table.append({"signal": row.signal, "classifier": row.name, **means,
                      "ca_std_subjects": float(subj.std()),
                      **{f"thesis_{k}": v for k, v in zip(METRICS, row.thesis, strict=True)}})
        lines.append(f"| {row.signal} | {row.name} | {means['ca']:.2f} (±{subj.std():.2f}) | "
                     f"{means['tpr']:.2f} | {means['fpr']:.2f} | {means['kappa']:.2f} | {ref} |")
    write_csv(args.out / "table_4_1.csv", table)
    md = "\n".join(lines) + "\n"
    atomic_write_text(args.out / "table_4_1.md", md)

    f_lines = ["| signal | parameter | classifiers | χ²_F | critical (df) | H0 | thesis χ²_F "
               "/ critical |", "|---|---|---|---|---|---|---|"]
    thesis_43 = {("MI", "ca"): "71.52 / 16.91", ("MI", "kappa"): "61.66 / 16.91",
                 ("P300", "ca"): "65.13 / 15.50", ("P300", "kappa"): "33.03 / 15.50"}
    for signal in ("MI", "P300"):
        names = sorted({r["classifier"] for r in results if r["signal"] == signal})
        if len(names) < 2 or len(args.subjects) < 2:
            continue
        for key in ("ca", "kappa"):
            f = friedman_test(_subject_means(results, signal, names, key))
            f_lines.append(f"| {signal} | {key} | {len(names)} | {f.chi2_f:.2f} | "
                           f"{f.critical:.2f} ({f.dof}) | "
                           f"{'rejected' if f.rejected else 'accepted'} | "
                           f"{thesis_43[(signal, key)]} |")
    md43 = "\n".join(f_lines) + "\n"
    atomic_write_text(args.out / "table_4_3.md", md43)
    print("\nTable 4.1 (ours: mean over subjects of per-subject means; ± std across subjects)\n")
    print(md)
    print("Table 4.3 (Friedman tests over subjects, ranks from per-subject means)\n")
    print(md43)
    print(f"outputs: {args.out}")


if __name__ == "__main__":
    main()
