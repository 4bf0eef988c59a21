"""Every named classifier fits and beats chance on an easy problem."""

from __future__ import annotations

import numpy as np
import pytest

from eegnets.classifiers import CLASSIFIERS, make_classifier


@pytest.mark.parametrize("name", sorted(CLASSIFIERS))
def test_named_classifier_on_shifted_gaussians(name):
    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 100)
    X = (rng.standard_normal((200, 4)) + 2.0 * y[:, None]) * 1e-5       # volt-scale
    clf = make_classifier(name).fit(X[::2], y[::2])
    assert clf.score(X[1::2], y[1::2]) > 0.85


def test_unknown_name_and_params():
    with pytest.raises(ValueError, match="name must be one of 'lsvm'"):
        make_classifier("svm")
    svc = make_classifier("rbf_svm", scale=False, C=3.0)
    assert svc.C == 3.0 and svc.kernel == "rbf"


def test_decoders_build_from_hydra_style_configs():
    """Plain-argument constructors: a Hydra ``_target_`` node builds a whole decoder."""
    import pickle

    from hydra.utils import instantiate

    cfg = {"_target_": "sklearn.pipeline.make_pipeline", "_args_": [
        {"_target_": "eegnets.features.FilterBankCSP", "sfreq_hz": 200.0,
         "bands_hz": [[8.0, 12.0], [12.0, 16.0]], "n_filters": 1, "k_best": 2},
        {"_target_": "eegnets.classifiers.two_stage_mi_svm", "rest_label": 2,
         "left_label": 0, "right_label": 1}]}
    pipe = instantiate(cfg)
    rng = np.random.default_rng(0)
    X = rng.standard_normal((30, 3, 200))
    y = np.repeat([0, 1, 2], 10)
    X[y == 0, 0] *= 3.0
    X[y == 1, 1] *= 3.0
    pipe.fit(X, y)
    restored = pickle.loads(pickle.dumps(pipe))                # checkpointable
    np.testing.assert_array_equal(restored.predict(X), pipe.predict(X))
    assert pipe.score(X, y) > 0.8
