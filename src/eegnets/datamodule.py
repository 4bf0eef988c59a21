"""LightningDataModule for one subject (or, across subjects, one held-out subject) and one
evaluation run.

It splits the subject's epochs (``splits``), fits the spatial projection on the fitting part
of the training data only (never on validation or test trials), and serves tensors.
"""

from __future__ import annotations

import lightning as L
import numpy as np
import torch
from sklearn.base import clone
from torch.utils.data import DataLoader, TensorDataset

from eegnets.epochs import SubjectEpochs
from eegnets.projections import SpatialProjection
from eegnets.splits import split_validation, train_test_indices


class EEGDataModule(L.LightningDataModule):
    """Train / validation / test loaders of ``epochs`` for run ``run`` of ``protocol``.

    ``seed`` draws the validation share and the batch order of this run; ``split_seed``
    (default ``seed``) the k folds, so that every run of one experiment can share it and the
    runs' test folds partition the trials (as the reference rows' folds do).
    """

    def __init__(self, epochs: SubjectEpochs, projection: SpatialProjection,
                 protocol: str = "session", run: int = 0, n_folds: int = 5,
                 val_fraction: float = 0.2, batch_size: int = 32, seed: int = 0,
                 num_workers: int = 0, split_seed: int | None = None) -> None:
        super().__init__()
        self.epochs = epochs
        self.projection = clone(projection)
        self.protocol, self.run, self.n_folds = protocol, run, n_folds
        self.val_fraction, self.batch_size, self.seed = val_fraction, batch_size, seed
        self.num_workers = num_workers
        self.split_seed = seed if split_seed is None else split_seed
        self._is_setup = False

    def setup(self, stage: str | None = None) -> None:
        """Split the trials and fit the projection (once; later calls do nothing)."""
        if self._is_setup:
            return
        e = self.epochs
        train, self.test_idx = train_test_indices(
            e.y, e.session, self.protocol, self.run, n_folds=self.n_folds, seed=self.split_seed,
            trial_subject=e.trial_subject, held_out=e.subject)
        self.fit_idx, self.val_idx = split_validation(train, e.y, self.val_fraction, self.seed)
        self.projection.fit(e.X[self.fit_idx], e.y[self.fit_idx])
        self._is_setup = True

    @property
    def n_chans(self) -> int:
        return self.epochs.X.shape[1]

    @property
    def n_times(self) -> int:
        return self.epochs.X.shape[2]

    @property
    def n_components(self) -> int:
        return self.projection.filters_.shape[0]

    def class_weights(self) -> list[float]:
        """Inverse-frequency weights of the fitting trials (mean weight 1)."""
        counts = np.bincount(self.epochs.y[self.fit_idx], minlength=len(self.epochs.class_names))
        w = counts.sum() / (len(counts) * np.maximum(counts, 1))
        return w.tolist()

    def _loader(self, idx: np.ndarray, shuffle: bool) -> DataLoader:
        ds = TensorDataset(torch.from_numpy(self.epochs.X[idx]),
                           torch.from_numpy(self.epochs.y[idx]))
        gen = torch.Generator().manual_seed(self.seed)
        return DataLoader(ds, batch_size=self.batch_size, shuffle=shuffle, generator=gen,
                          num_workers=self.num_workers)

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.fit_idx, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_idx, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.test_idx, shuffle=False)
