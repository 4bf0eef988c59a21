"""Independent component analysis over channels (1.6.1.1; the ICA + CNN row of Table 4.1),
``S = W (X - mean)`` with ``W`` the FastICA unmixing matrix fitted on all training samples."""

from __future__ import annotations

import numpy as np
from sklearn.decomposition import FastICA

from eegnets.projections import SpatialProjection


class ICAProjection(SpatialProjection):
    """FastICA unmixing (scikit-learn) of the pooled training samples: (n, C, T) epochs ->
    (n, L, T) independent components, L = ``n_components`` (None: all C). Labels unused.
    With ``standardize`` (default) each component has unit variance on the training data.

    Parameters
    ----------
    n_components : int or None
        Independent components kept; ``None`` keeps one per channel.
    max_iter : int
        FastICA iterations.
    random_state : int or None
        Seed of FastICA's initialisation.
    standardize : bool
        Scale each component to unit variance on the training data.
    """

    def __init__(self, n_components: int | None = None, max_iter: int = 500,
                 random_state: int | None = 0, standardize: bool = True) -> None:
        super().__init__(standardize=standardize)
        self.n_components = n_components
        self.max_iter = max_iter
        self.random_state = random_state

    def _fit_filters(self, X: np.ndarray, y: np.ndarray | None
                     ) -> tuple[np.ndarray, np.ndarray]:
        if self.n_components is not None and not 1 <= self.n_components <= X.shape[1]:
            raise ValueError(f"n_components must be in 1..{X.shape[1]} (channels) or None, got "
                             f"{self.n_components}")
        samples = X.transpose(0, 2, 1).reshape(-1, X.shape[1])
        scale = samples.std()             # FastICA's tolerance assumes data of order 1
        ica = FastICA(n_components=self.n_components, whiten="unit-variance",
                      max_iter=self.max_iter, random_state=self.random_state)
        ica.fit(samples / scale)
        w = ica.components_ / scale
        return w, -w @ ica.mean_ * scale
