"""Thesis chapter 3's detector tables from real runs, beside the thesis' values: Table 3.1
(MI, ErrP and SSVEP detectors compared) and Tables 3.2-3.4 (the chosen detectors per
subject: CSP + RBF-SVM for MI, AAR + linear SVM for ErrP, the thresholded Welch peak for
SSVEP; 3.3.1-3.3.3).

MI here is left vs right hand (the direction command of chapter 3). "Temporal feature" rows
use the decimated 1-10 Hz samples; the "FFT" row is the single-peak detector on one
periodogram of the whole epoch without the dominance threshold. A rejected SSVEP trial (no
single dominant peak) counts as an error. Two SSVEP rows are ours, not the thesis': the
peak over its neighbouring bins (SNR) and the PSD over the training trials' mean PSD
(``SinglePeakDetector(peak=...)``); the raw peak of 3.3.3 is swamped by the 1/f background
and the alpha rhythm near the 10 Hz stimulus.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.pipeline import make_pipeline

from bcirun.cli import RunOutputs
from eegnets.classifiers import make_classifier
from eegnets.epochs import SubjectEpochs
from eegnets.features import AARFeatures, DWTFeatures, HjorthFeatures, SpectralPowerFeatures
from eegnets.features.csp_variants import csp_log_variance
from eegnets.features.samples import DecimatedSamples
from eegnets.features.ssvep import CCAClassifier, SinglePeakDetector
from eegnets.reporting import subject_table_markdown, summarize_subjects
from eegnets.tables import METRICS, Row, comparison_table, run_rows, signal_overrides

Factory = Callable[[SubjectEpochs], BaseEstimator]
LEFT_RIGHT = ["data.source.classes=[left,right]", "data.paradigm.classes=[left,right]",
              "~data.paradigm.event_map.feet"]
DATA = {"MI": ("synthetic_mi", LEFT_RIGHT), "ErrP": ("synthetic_errp", []),
        "SSVEP": ("synthetic_ssvep", [])}
DEFAULT_OUT = "outputs/tables_chapter_3"


def _pipe(features: Callable[[SubjectEpochs], list[BaseEstimator]], clf: str,
          **params) -> Factory:
    return lambda e: make_pipeline(*features(e), make_classifier(clf, **params))


def csp(e: SubjectEpochs) -> list[BaseEstimator]:
    return [csp_log_variance(n_filters=2)]


def dwt(e: SubjectEpochs) -> list[BaseEstimator]:
    return [DWTFeatures()]


def hjorth(e: SubjectEpochs) -> list[BaseEstimator]:
    return [HjorthFeatures(log_activity=True)]


def aar(e: SubjectEpochs) -> list[BaseEstimator]:
    return [AARFeatures(sfreq_hz=e.sfreq, method="rls")]


def temporal(e: SubjectEpochs) -> list[BaseEstimator]:
    return [DecimatedSamples(step=5)]


def welch(e: SubjectEpochs) -> list[BaseEstimator]:
    return [SpectralPowerFeatures(sfreq_hz=e.sfreq, method="welch")]


def _row(signal: str, name: str, thesis: tuple[float, float, float, float],
         make: Factory) -> Row:
    return Row(signal, name, dict(zip(METRICS, thesis, strict=True)), make=make)


ROWS = (
    _row("MI", "CSP+KSVM-RBF", (91.31, 0.89, 0.04, 0.84), _pipe(csp, "rbf_svm")),
    _row("MI", "CSP+LSVM", (90.11, 0.89, 0.05, 0.83), _pipe(csp, "lsvm")),
    _row("MI", "CSP+QDA", (87.19, 0.85, 0.06, 0.79), _pipe(csp, "qda")),
    _row("MI", "DWT+KSVM-RBF", (84.45, 0.83, 0.07, 0.84), _pipe(dwt, "rbf_svm")),
    _row("MI", "DWT+QDA", (88.56, 0.89, 0.05, 0.80), _pipe(dwt, "qda")),
    _row("MI", "Hjorth+KSVM-RBF", (82.38, 0.81, 0.09, 0.75), _pipe(hjorth, "rbf_svm")),
    _row("MI", "Hjorth+QDA", (80.62, 0.80, 0.09, 0.72), _pipe(hjorth, "qda")),
    _row("ErrP", "AAR+LSVM", (92.71, 0.91, 0.04, 0.82),
         _pipe(aar, "lsvm", class_weight="balanced")),
    _row("ErrP", "AAR+LDA", (90.18, 0.85, 0.06, 0.80), _pipe(aar, "lda")),
    _row("ErrP", "Temporal Feature+ANN", (83.13, 0.82, 0.07, 0.76), _pipe(temporal, "mlp")),
    _row("ErrP", "Temporal Feature+LDA", (80.52, 0.79, 0.08, 0.74), _pipe(temporal, "lda")),
    _row("ErrP", "SWLDA", (91.23, 0.90, 0.04, 0.81),
         lambda e: make_pipeline(DecimatedSamples(step=5), make_classifier("swlda",
                                                                          scale=False))),
    _row("SSVEP", "PSD(Welch)+Threshold", (92.89, 0.92, 0.04, 0.86),
         lambda e: SinglePeakDetector(sfreq_hz=e.sfreq)),
    Row("SSVEP", "PSD(Welch) SNR+Threshold (ours)", {},  # peaks over their neighbours
        make=lambda e: SinglePeakDetector(sfreq_hz=e.sfreq, peak="snr")),
    Row("SSVEP", "PSD(Welch)/training mean, argmax (ours)", {},  # no dominance test
        make=lambda e: SinglePeakDetector(sfreq_hz=e.sfreq, peak="baseline",
                                          min_peak_ratio=1.0)),
    _row("SSVEP", "PSD(Welch)+LSVM", (93.80, 0.93, 0.03, 0.85), _pipe(welch, "lsvm")),
    _row("SSVEP", "FFT", (88.81, 0.87, 0.05, 0.78),
         lambda e: SinglePeakDetector(sfreq_hz=e.sfreq, min_peak_ratio=1.0,
                                      welch_window_s=e.X.shape[-1] / e.sfreq)),
    _row("SSVEP", "CCA", (94.96, 0.94, 0.02, 0.88), lambda e: CCAClassifier(sfreq_hz=e.sfreq)),
)
CHOSEN = {"MI": ("CSP+KSVM-RBF", "Table 3.2"), "ErrP": ("AAR+LSVM", "Table 3.3"),
          "SSVEP": ("PSD(Welch)+Threshold", "Table 3.4")}


def chapter_3_tables(args: argparse.Namespace) -> RunOutputs:
    """Run the rows of Table 3.1 for ``args.signals`` and the chosen detector's per-subject
    table (Tables 3.2-3.4).

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`eegnets.tables.table_parser`.

    Returns
    -------
    RunOutputs
        ``rows.csv``, ``table_3_1.csv``, ``table_3_<k>.csv`` of each signal and
        ``tables_chapter_3.md``, also printed.
    """
    results: list[dict] = []
    for signal in args.signals:
        results += run_rows([r for r in ROWS if r.signal == signal],
                            signal_overrides(args, signal, DATA),
                            args.subjects, args.runs, args.seed, args.out / signal)
    table, md = comparison_table([r for r in ROWS if r.signal in args.signals], results,
                                 (*METRICS, "ct_s"))
    tables = {"rows.csv": results, "table_3_1.csv": table}
    out = ["# Table 3.1 (detectors compared; mean over subjects, ± std across subjects)\n", md]
    for signal in args.signals:
        name, title = CHOSEN[signal]
        summary = summarize_subjects([r for r in results if r["signal"] == signal
                                      and r["classifier"] == name])
        tables[f"{title.replace(' ', '_').replace('.', '_').lower()}.csv"] = summary
        out.append(subject_table_markdown(summary, f"{title}: {signal}, {name}"))
    text = "\n".join(out)
    return RunOutputs(tables=tables, texts={"tables_chapter_3.md": text}, printed=text)
