"""Thesis Table 4.1 (comparison of EEG classifiers) and Table 4.3 (Friedman tests) from real
runs: every row is trained and tested on the chosen data and protocol (within subject by
default), and printed beside the thesis' value.

Rows are scikit-learn pipelines (features + classifier, ``eegnets.evaluation``) or CNN
experiments of ``train.py`` (``eegnets.training``), both on the same subjects, split
protocol and runs. "Features + CNN" rows feed feature maps (STFT log-power maps, stationary
wavelet details, or the mRMR-selected samples as one row) to the same Fig. 4.2 CNN through
``eegnets.classifiers.cnn.CNNClassifier``. A row left out with --rows is printed as "not
run". Reference rows (not in the thesis) join the same runs when their optional package is
installed (``pip install -e '.[reference]'``; otherwise "not run", with a note): a
Riemannian pipeline (pyRiemann: tangent space of covariances, xDAWN covariances for P300)
and a braindecode network (ShallowFBCSPNet for MI, EEGNet for P300; budget in
``eegnets.reference.BRAINDECODE_BUDGET``). ``--protocol loso`` evaluates every row leaving
one subject out.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from bcirun.cli import RunOutputs
from eegnets.classifiers import make_classifier
from eegnets.classifiers.cnn import CNNClassifier
from eegnets.epochs import SubjectEpochs
from eegnets.features import MRMRSelector, STFTFeatures
from eegnets.features.csp_variants import csp_log_variance
from eegnets.features.maps import FlattenMaps, WaveletMaps
from eegnets.features.samples import DecimatedSamples
from eegnets.tables import (
    METRICS,
    Row,
    comparison_table,
    friedman_table,
    reference_rows,
    run_rows,
    signal_overrides,
)

DATA = {"MI": ("synthetic_mi", ()), "P300": ("synthetic_p300", ())}
DEFAULT_OUT = "outputs/table_4_1"
THESIS_4_3 = {("MI", "ca"): "71.52 / 16.91", ("MI", "kappa"): "61.66 / 16.91",
              ("P300", "ca"): "65.13 / 15.50", ("P300", "kappa"): "33.03 / 15.50"}


def _row(signal: str, name: str, thesis: tuple[float, float, float, float], **kw) -> Row:
    """A Table 4.1 row; ``thesis`` is (CA %, TPR, FPR, kappa)."""
    return Row(signal, name, dict(zip(METRICS, thesis, strict=True)), **kw)


def _csp(name: str, **params) -> Callable[[SubjectEpochs], BaseEstimator]:
    """One-vs-rest CSP log-variance features (eqs. 4.1, 2.30) + a registry classifier."""
    return lambda e: make_pipeline(csp_log_variance(n_filters=2),
                                   make_classifier(name, **params))


def _samples(name: str, **params) -> Callable[[SubjectEpochs], BaseEstimator]:
    """Decimated 1-10 Hz samples of Fz/Cz/Pz + a registry classifier."""
    return lambda e: make_pipeline(DecimatedSamples(step=5), make_classifier(name, **params))


ROWS = (
    _row("MI", "LSVM", (85.80, 0.85, 0.07, 0.83), make=_csp("lsvm")),
    _row("MI", "KSVM-RBF", (87.55, 0.86, 0.06, 0.86), make=_csp("rbf_svm")),
    _row("MI", "IT2FS", (90.54, 0.88, 0.06, 0.88), make=_csp("it2fs")),
    _row("MI", "GT2FS", (90.65, 0.89, 0.04, 0.87), make=_csp("gt2fs")),
    _row("MI", "BPNN", (89.82, 0.86, 0.08, 0.82), make=_csp("mlp")),
    _row("MI", "CNN", (92.26, 0.92, 0.04, 0.89), experiment="mi_cnn"),
    _row("MI", "STFT + CNN", (94.32, 0.94, 0.05, 0.90), make=lambda e: make_pipeline(
        STFTFeatures(sfreq_hz=e.sfreq, flatten=False), FlattenMaps(),
        CNNClassifier(kernel_time=(3, 3, 3), pool_time=(1, 1, 2)))),
    _row("MI", "DWT + CNN", (94.75, 0.95, 0.04, 0.90), make=lambda e: make_pipeline(
        WaveletMaps(level=3), CNNClassifier(kernel_time=(11, 7, 5), pool_time=(8, 4, 4)))),
    _row("MI", "CSP + CNN", (95.58, 0.96, 0.05, 0.91), experiment="mi_csp_cnn"),
    _row("P300", "SWLDA", (90.23, 0.84, 0.07, 0.83), make=_samples("swlda", scale=False)),
    _row("P300", "LSVM", (90.81, 0.86, 0.05, 0.86), make=_samples("lsvm",
                                                                 class_weight="balanced")),
    _row("P300", "KSVM-RBF", (92.56, 0.90, 0.05, 0.88), make=_samples("rbf_svm",
                                                                     class_weight="balanced")),
    _row("P300", "BPNN", (89.80, 0.84, 0.04, 0.86), make=_samples("mlp")),
    _row("P300", "CNN", (93.95, 0.90, 0.04, 0.90), experiment="p300_cnn"),
    _row("P300", "ICA + CNN", (95.12, 0.91, 0.04, 0.90), experiment="p300_ica_cnn"),
    _row("P300", "MRMR + CNN", (94.05, 0.90, 0.03, 0.89), make=lambda e: make_pipeline(
        DecimatedSamples(step=5), StandardScaler(), MRMRSelector(n_features=20),
        CNNClassifier(kernel_time=(5, 3, 3), pool_time=(2, 2, 2), max_epochs=15))),
    _row("P300", "PCA + CNN", (96.30, 0.91, 0.03, 0.90), experiment="p300_pca_cnn"),
)


REFERENCES, REFERENCE_NOTES = reference_rows(list(DATA))


def table_4_1(args: argparse.Namespace) -> RunOutputs:
    """Run the rows of Table 4.1 (with the installed reference decoders) for ``args.signals``
    and the Friedman tests of Table 4.3.

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`eegnets.tables.table_parser`, plus ``rows``: only these
        classifier names (all when empty); a row left out is printed as "not run".

    Returns
    -------
    RunOutputs
        ``rows.csv``, ``table_4_1.csv``, ``table_4_1.md`` and ``table_4_3.md``; the two
        tables and the notes on skipped reference rows are printed.
    """
    results: list[dict] = []
    for signal in args.signals:
        rows = [r for r in ROWS + REFERENCES
                if r.signal == signal and (not args.rows or r.name in args.rows)]
        results += run_rows(rows, signal_overrides(args, signal, DATA), args.subjects,
                            args.runs, args.seed, args.out / signal)
    table, md = comparison_table(ROWS + REFERENCES, results, (*METRICS, "ct_s"))
    md43 = friedman_table(results, args.signals, THESIS_4_3)
    printed = ("\nTable 4.1 (ours: mean over subjects of per-subject means; ± std across "
               f"subjects)\n\n{md}\nTable 4.3 (Friedman tests over subjects, ranks from "
               f"per-subject means)\n\n{md43}\n"
               + "".join(f"note: {note}\n" for note in REFERENCE_NOTES))
    return RunOutputs(tables={"rows.csv": results, "table_4_1.csv": table},
                      texts={"table_4_1.md": md, "table_4_3.md": md43},
                      printed=printed.rstrip("\n"))
