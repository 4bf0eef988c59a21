"""Classical reference decoders used to calibrate and sanity-check the synthetic data."""

from __future__ import annotations

from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.pipeline import Pipeline

from eegnets.projections import LogVariance, OneVsRestCSP


def csp_lda(n_filters: int = 2) -> Pipeline:
    """One-vs-rest CSP log-variance features + LDA: the textbook MI decoder."""
    return Pipeline([("csp", OneVsRestCSP(n_filters=n_filters)), ("logvar", LogVariance()),
                     ("lda", LinearDiscriminantAnalysis())])
