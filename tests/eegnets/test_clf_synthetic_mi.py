"""The 2-stage MI decoder (2.4.3.3) on the repository's synthetic motor imagery with rest."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.pipeline import make_pipeline

from eegnets.classifiers import two_stage_mi_svm
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.features import (
    MagnitudePhaseCSP,
    RegularizedCSP,
    csp_log_variance,
)
from eegnets.montage import MI_CHANNELS
from eegnets.preprocessing import BandpassSpec
from eegnets.projections import LogVariance
from eegnets.synthetic import SyntheticMotorImagery

CLASSES = ("left", "right", "rest")


@pytest.fixture(scope="module")
def mi_rest_epochs():
    source = SyntheticMotorImagery(n_subjects=1, n_sessions=1, trials_per_session=60,
                                   classes=CLASSES)
    paradigm = Paradigm(name="mi_rest", classes=CLASSES,
                        event_map={c: c for c in CLASSES}, ignore=("fixation",),
                        picks=MI_CHANNELS, tmin_s=0.5, tmax_s=3.5,
                        band=BandpassSpec(8.0, 24.0, "ellip", 3))
    return load_subject_epochs(source, 1, paradigm)


@pytest.mark.parametrize("features", ["csp", "rcsp", "mpcsp"])
def test_two_stage_svm_well_above_chance(mi_rest_epochs, features):
    extractor = {"csp": csp_log_variance(n_filters=2),
                 "rcsp": make_pipeline(RegularizedCSP(n_filters=2, beta=0.05),
                                       LogVariance()),
                 "mpcsp": MagnitudePhaseCSP(n_filters=2)}[features]
    ep = mi_rest_epochs
    rest, left, right = (CLASSES.index(c) for c in ("rest", "left", "right"))
    pipe = make_pipeline(extractor, two_stage_mi_svm(rest, left, right))
    cv = StratifiedKFold(4, shuffle=True, random_state=0)
    acc = cross_val_score(pipe, ep.X, ep.y, cv=cv)
    assert np.bincount(ep.y).tolist() == [20, 20, 20]
    assert acc.mean() > 0.6                                  # chance: 1/3
