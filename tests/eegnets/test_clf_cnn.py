"""The scikit-learn CNN and the feature maps it reads (Table 4.1 "features + CNN" rows)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from sklearn.pipeline import make_pipeline

from eegnets.classifiers.cnn import CNNClassifier
from eegnets.features.maps import FlattenMaps, WaveletMaps


def test_flatten_maps_and_wavelet_maps_shapes():
    assert FlattenMaps().transform(np.zeros((2, 3, 4, 5))).shape == (2, 12, 5)
    maps = WaveletMaps(level=3).fit(None).transform(np.zeros((2, 3, 101)))
    assert maps.shape == (2, 9, 96)
    with pytest.raises(ValueError, match="wavelet must be"):
        WaveletMaps(wavelet="nope").fit(None)


def test_wavelet_levels_separate_frequencies():
    t = np.arange(512) / 200.0
    fast = np.sin(2 * np.pi * 60 * t)[None, None]     # in level 1's band (50-100 Hz)
    slow = np.sin(2 * np.pi * 8 * t)[None, None]      # below level 3's band (12.5-25 Hz)
    wm = WaveletMaps(level=3).fit(None)
    e_fast = (wm.transform(fast)[0] ** 2).mean(axis=1)
    e_slow = (wm.transform(slow)[0] ** 2).mean(axis=1)
    assert e_fast[0] > 10 * e_fast[2]
    assert e_slow[2] > 10 * e_slow[0]


@pytest.mark.slow
def test_cnn_classifier_learns_separable_maps():
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)

    def maps(n):
        y = np.repeat([0, 1], n // 2)
        X = rng.standard_normal((n, 4, 32))
        X[y == 1, 2] *= 3.0                               # class 1: power in row 2
        return X, np.array(["a", "b"])[y]

    X, y = maps(160)
    Xt, yt = maps(60)
    clf = make_pipeline(CNNClassifier(max_epochs=15, random_state=0)).fit(X, y)
    assert (clf.predict(Xt) == yt).mean() > 0.9
    assert clf.predict_proba(Xt).shape == (60, 2)
    # 2-D features are read as one row
    assert CNNClassifier._maps(np.zeros((3, 7))).shape == (3, 1, 7)
