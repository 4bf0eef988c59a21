"""LightningDataModule for one subject (or, across subjects, one held-out subject) and one
evaluation run.

It splits the subject's epochs (``splits``), fits the spatial projection on the fitting part
of the training data only (never on validation or test trials), and serves tensors.
"""

from __future__ import annotations

import copy

import lightning as L
import numpy as np
import torch
from sklearn.base import clone
from torch.utils.data import DataLoader, TensorDataset

from eegnets.epochs import SubjectEpochs
from eegnets.projections import SpatialProjection
from eegnets.small_data import crop_starts, sliding_crops
from eegnets.splits import split_validation, train_test_indices


class EEGDataModule(L.LightningDataModule):
    """Train / validation / test loaders of ``epochs`` for run ``run`` of ``protocol``.

    ``seed`` draws the validation share and the batch order of this run; ``split_seed``
    (default ``seed``) the k folds, so that every run of one experiment can share it and the
    runs' test folds partition the trials (as the reference rows' folds do).

    ``crop_samples`` (default ``None``: whole epochs) serves ``n_crops`` sliding crops of
    every epoch (``eegnets.small_data.sliding_crops``) as separate examples with the
    epoch's label, in every loader; ``n_times`` is then the crop length. The projection is
    fitted on the whole fitting epochs; with ``fit_projection=False`` an already fitted
    ``projection`` (a pre-trained decoder's, ``model.pretrain``) is used unchanged.
    """

    def __init__(self, epochs: SubjectEpochs, projection: SpatialProjection,
                 protocol: str = "session", run: int = 0, n_folds: int = 5,
                 val_fraction: float = 0.2, batch_size: int = 32, seed: int = 0,
                 num_workers: int = 0, split_seed: int | None = None,
                 crop_samples: int | None = None, n_crops: int = 1,
                 fit_projection: bool = True) -> None:
        super().__init__()
        self.epochs = epochs
        self.fit_projection = fit_projection
        self.projection = clone(projection) if fit_projection else copy.deepcopy(projection)
        self.protocol, self.run, self.n_folds = protocol, run, n_folds
        self.val_fraction, self.batch_size, self.seed = val_fraction, batch_size, seed
        self.num_workers = num_workers
        self.split_seed = seed if split_seed is None else split_seed
        self.crop_samples, self.n_crops = crop_samples, n_crops
        if crop_samples is not None:
            crop_starts(epochs.X.shape[2], crop_samples, n_crops)  # fails early if too long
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
        if self.fit_projection:
            self.projection.fit(e.X[self.fit_idx], e.y[self.fit_idx])
        self._is_setup = True

    @property
    def n_chans(self) -> int:
        return self.epochs.X.shape[1]

    @property
    def n_times(self) -> int:
        return self.epochs.X.shape[2] if self.crop_samples is None else self.crop_samples

    @property
    def n_components(self) -> int:
        return self.projection.filters_.shape[0]

    def class_weights(self) -> list[float]:
        """Inverse-frequency weights of the fitting trials (mean weight 1)."""
        counts = np.bincount(self.epochs.y[self.fit_idx], minlength=len(self.epochs.class_names))
        w = counts.sum() / (len(counts) * np.maximum(counts, 1))
        return w.tolist()

    def examples(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The epochs ``idx`` as the network sees them: (n, C, T) and (n,) labels, or with
        crops (n x n_crops, C, crop_samples), the crops of one epoch next to each other."""
        X, y = self.epochs.X[idx], self.epochs.y[idx]
        if self.crop_samples is None:
            return X, y
        crops = sliding_crops(X, self.crop_samples, self.n_crops)
        return crops.reshape(-1, *crops.shape[2:]), np.repeat(y, self.n_crops)

    def _loader(self, idx: np.ndarray, shuffle: bool) -> DataLoader:
        X, y = self.examples(idx)
        ds = TensorDataset(torch.from_numpy(np.ascontiguousarray(X)), torch.from_numpy(y))
        gen = torch.Generator().manual_seed(self.seed)
        return DataLoader(ds, batch_size=self.batch_size, shuffle=shuffle, generator=gen,
                          num_workers=self.num_workers)

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.fit_idx, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_idx, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.test_idx, shuffle=False)
