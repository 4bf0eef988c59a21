"""Classical reference decoders used to calibrate and sanity-check the synthetic data."""

from __future__ import annotations

from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.pipeline import Pipeline, make_pipeline

from eegnets.features.csp_variants import csp_log_variance


def csp_lda(n_filters: int = 2) -> Pipeline:
    """One-vs-rest CSP log-variance features + LDA: the textbook MI decoder."""
    return make_pipeline(csp_log_variance(n_filters=n_filters), LinearDiscriminantAnalysis())
