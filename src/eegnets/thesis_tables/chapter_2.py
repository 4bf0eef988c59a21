"""Thesis chapter 2's decoder tables from real runs, beside the thesis' values:
Table 2.4 (CSP variants for MI, with training time), Table 2.5 (the proposed SSVEP, MI and
P300 decoders per subject), Tables 2.11-2.13 (classifier rank tables) and Table 2.10 (their
Friedman tests).

The decoders follow 2.4: SSVEP = Welch power at the stimulus grid (198 features, 2.4.2.2)
-> PSO selection (2.4.2.3) -> hierarchical linear SVM (2.4.2.4, here over the three
stimulus classes: the synthetic SSVEP data have no "no SSVEP" trials); MI = CSP
log-variance -> 2-stage RBF-SVM (rest vs MI, then left vs right; 2.4.3.3) on left / right /
rest trials; P300 = AAR(6) by RLS with 50 ms window averaging (2.4.4.2) -> PSO -> linear
SVM (2.4.4.3-2.4.4.4). The rank tables swap the classifier and keep the features.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.pipeline import make_pipeline

from bcirun.cli import RunOutputs
from eegnets.classifiers import CascadeClassifier, make_classifier, two_stage_mi_svm
from eegnets.epochs import SubjectEpochs
from eegnets.features import AARFeatures, FilterBankCSP, MagnitudePhaseCSP, PSOSelector
from eegnets.features.csp_variants import csp_log_variance
from eegnets.features.ssvep import SpectralPowerFeatures
from eegnets.reporting import subject_table_markdown, summarize_subjects
from eegnets.tables import Row, comparison_table, friedman_table, run_rows, signal_overrides

Factory = Callable[[SubjectEpochs], BaseEstimator]
MI_WITH_REST = ["data.source.classes=[left,right,rest]",
                "data.paradigm.classes=[left,right,rest]",
                "+data.paradigm.event_map.rest=rest", "~data.paradigm.event_map.feet",
                "data.paradigm.ignore=[fixation]"]
DATA = {"SSVEP": ("synthetic_ssvep", []), "MI": ("synthetic_mi", MI_WITH_REST),
        "P300": ("synthetic_p300", [])}
DEFAULT_OUT = "outputs/tables_chapter_2"


def ssvep_features(e: SubjectEpochs) -> list[BaseEstimator]:
    return [SpectralPowerFeatures(sfreq_hz=e.sfreq, method="welch"), PSOSelector(n_features=20)]


def mi_features(e: SubjectEpochs) -> list[BaseEstimator]:
    return [csp_log_variance(n_filters=2)]


def p300_features(e: SubjectEpochs) -> list[BaseEstimator]:
    return [AARFeatures(sfreq_hz=e.sfreq, method="rls"), PSOSelector(n_features=20)]


FEATURES = {"SSVEP": ssvep_features, "MI": mi_features, "P300": p300_features}


def _with(signal: str, name: str, **params) -> Factory:
    """The signal's features followed by a registry classifier."""
    return lambda e: make_pipeline(*FEATURES[signal](e), make_classifier(name, **params))


def proposed(signal: str) -> Factory:
    """The decoder of 2.4 for ``signal`` (see the module docstring)."""
    def make(e: SubjectEpochs) -> BaseEstimator:
        idx = {c: i for i, c in enumerate(e.class_names)}
        if signal == "SSVEP":
            clf = CascadeClassifier(order=tuple(range(len(e.class_names))),
                                    estimator=make_classifier("lsvm"))
        elif signal == "MI":
            clf = two_stage_mi_svm(idx["rest"], idx["left"], idx["right"])
        else:
            clf = make_classifier("lsvm", class_weight="balanced")
        return make_pipeline(*FEATURES[signal](e), clf)
    return make


TABLE_2_4 = (
    Row("MI", "Classical CSP + RBF-SVM", {"ca": 94.1, "kappa": 0.89, "train_s": 0.4232},
        make=_with("MI", "rbf_svm")),
    Row("MI", "FBCSP + LDA", {"ca": 97.3, "kappa": 0.86, "train_s": 3.2658},
        make=lambda e: make_pipeline(FilterBankCSP(sfreq_hz=e.sfreq), make_classifier("lda"))),
    Row("MI", "MPCSP + RBF-SVM", {"ca": 98.6, "kappa": 0.92, "train_s": 3.8249},
        make=lambda e: make_pipeline(MagnitudePhaseCSP(), make_classifier("rbf_svm"))),
)
# Table 2.5 averages (CA %, TPR, FPR, kappa, CT s) of the proposed decoders
TABLE_2_5 = {"SSVEP": (95.9, 0.92, 0.04, 0.91, 0.091), "MI": (98.1, 0.93, 0.04, 0.89, 0.422),
             "P300": (93.3, 0.90, 0.03, 0.89, 0.108)}
# Tables 2.11-2.13: rank-sum totals of the compared classifiers
RANK_ROWS = {
    "SSVEP": {"LSVM": ("lsvm", 12), "QDA": ("qda", 18), "LDA": ("lda", 34), "k-NN": ("knn", 37),
              "BPNN": ("mlp", 49)},
    "MI": {"RBF-SVM": ("rbf_svm", 11), "LSVM": ("lsvm", 19), "QDA": ("qda", 31),
           "LDA": ("lda", 39), "k-NN": ("knn", 50)},
    "P300": {"LSVM": ("lsvm", 10), "QDA": ("qda", 21), "LDA": ("lda", 31), "k-NN": ("knn", 39),
             "BPNN": ("mlp", 49)},
}
THESIS_2_10 = {("SSVEP", "ca"): "35.76 / 9.48", ("MI", "ca"): "38.56 / 9.48",
               ("P300", "ca"): "36.86 / 9.48"}


def chapter_2_tables(args: argparse.Namespace) -> RunOutputs:
    """Run every row of Tables 2.4, 2.5 and 2.10-2.13 for ``args.signals``.

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`eegnets.tables.table_parser` (``signals``, ``subjects``,
        ``runs``, ``seed``, ``protocol``, ``data``, ``override``, ``out``: the runs of
        ``train.py`` rows go into ``out / SIGNAL``).

    Returns
    -------
    RunOutputs
        ``rows.csv`` (one row per subject x run x classifier), ``table_2_4.csv``,
        ``table_2_5_<signal>.csv`` and ``tables_chapter_2.md``, also printed.
    """
    results: list[dict] = []
    rank_rows = []
    for signal in args.signals:
        rows = [Row(signal, "proposed", {}, make=proposed(signal))]
        rows += [Row(signal, name, {}, make=_with(signal, clf))
                 for name, (clf, _) in RANK_ROWS[signal].items()]
        if signal == "MI":
            rows += list(TABLE_2_4)
        rank_rows += rows[1:1 + len(RANK_ROWS[signal])]
        results += run_rows(rows, signal_overrides(args, signal, DATA),
                            args.subjects, args.runs, args.seed, args.out / signal)
    tables = {"rows.csv": results}

    out = ["# Table 2.4 (MI CSP variants; CA %, kappa, training time s)\n"]
    if "MI" in args.signals:
        tables["table_2_4.csv"], md = comparison_table(TABLE_2_4, results,
                                                       ("ca", "kappa", "train_s"))
        out.append(md)
    out.append("# Table 2.5 (proposed decoders per subject, mean ± std over runs)\n")
    for signal in args.signals:
        mine = [r for r in results if r["signal"] == signal and r["classifier"] == "proposed"]
        summary = summarize_subjects(mine)
        tables[f"table_2_5_{signal.lower()}.csv"] = summary
        ref = dict(zip(("ca", "tpr", "fpr", "kappa", "ct_s"), TABLE_2_5[signal], strict=True))
        out.append(subject_table_markdown(summary, f"{signal} decoder",
                                          {"source": "Table 2.5 Avg", **ref}))
    out.append("# Tables 2.11-2.13 (classifiers compared on the same features; CA %)\n")
    thesis_ranks = {(s, n): total for s in RANK_ROWS for n, (_, total) in RANK_ROWS[s].items()}
    _, md = comparison_table(rank_rows, results, ("ca", "kappa", "ct_s"))
    out.append(md)
    out.append("Thesis rank sums: " + "; ".join(f"{s} {n} {t}" for (s, n), t in
                                                 thesis_ranks.items() if s in args.signals))
    out.append("\n# Table 2.10 (Friedman tests over subjects, classifiers of Tables "
               "2.11-2.13)\n")
    rank_results = [r for r in results if r["classifier"] in
                    {n for s in RANK_ROWS.values() for n in s}]
    out.append(friedman_table(rank_results, args.signals, THESIS_2_10, keys=("ca",)))
    text = "\n".join(out)
    return RunOutputs(tables=tables, texts={"tables_chapter_2.md": text}, printed=text)
