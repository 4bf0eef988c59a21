"""Feature extractors and selectors of the thesis (1.6.1.2-1.6.1.3, 2.4, 3.3), all
scikit-learn transformers on epochs (n, C, T) or feature matrices (n, M)."""

from eegnets.features.aar import AARFeatures, aar_coefficients
from eegnets.features.csp_variants import (
    FilterBankCSP,
    MagnitudePhaseCSP,
    RegularizedCSP,
    csp_log_variance,
)
from eegnets.features.erd import erd_ers_consistent, erd_ers_ground_truth, erd_ers_trace
from eegnets.features.ica import ICAProjection
from eegnets.features.selection import SWLDA, MRMRSelector, PSOSelector, obj3_terms
from eegnets.features.ssvep import (
    CCAClassifier,
    CCAFeatures,
    SinglePeakDetector,
    SpectralPowerFeatures,
    yule_walker_psd,
)
from eegnets.features.timefreq import DWTFeatures, HjorthFeatures, STFTFeatures

__all__ = ["AARFeatures", "CCAClassifier", "CCAFeatures", "DWTFeatures", "FilterBankCSP",
           "HjorthFeatures", "ICAProjection", "MRMRSelector", "MagnitudePhaseCSP",
           "PSOSelector", "RegularizedCSP", "STFTFeatures", "SWLDA", "SinglePeakDetector",
           "SpectralPowerFeatures", "aar_coefficients", "csp_log_variance",
           "erd_ers_consistent", "erd_ers_ground_truth", "erd_ers_trace", "obj3_terms",
           "yule_walker_psd"]
