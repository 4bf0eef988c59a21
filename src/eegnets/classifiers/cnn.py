"""The CNN of Fig. 4.2 behind the scikit-learn interface, for the "features + CNN" rows of
Table 4.1 (STFT + CNN, DWT + CNN, MRMR + CNN): it trains the same ``EEGDecoder`` as
``train.py`` (identity projection, standardised inputs) on feature maps (n, L, T).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from functools import partial

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from sklearn.base import BaseEstimator, ClassifierMixin
from torch.utils.data import DataLoader, TensorDataset

from eegnets.decoder import EEGDecoder
from eegnets.projections import IdentityProjection
from eegnets.splits import split_validation


class CNNClassifier(ClassifierMixin, BaseEstimator):
    """Fig. 4.2 CNN on (n, L, T) maps (2-D features (n, k) are read as one row, (n, 1, k)).

    A stratified ``val_fraction`` of the training trials picks the best epoch (lowest
    validation loss), as in ``train.py``.

    Parameters
    ----------
    n_filters, kernel_time, pool_time : sequence of int
        Filters, temporal kernel length and temporal pooling of each convolution block
        (:class:`eegnets.models.EEGCNN`).
    hidden : sequence of int
        Widths of the fully connected layers.
    dropout : float
        Dropout before each fully connected layer.
    max_epochs, batch_size : int
        Training length and batch size.
    lr, weight_decay : float
        AdamW learning rate and weight decay.
    val_fraction : float
        Stratified fraction of the training trials held out to pick the best epoch.
    random_state : int
        Seed of the split, the initialisation and the batch order.

    Attributes
    ----------
    classes_ : ndarray
        The training classes.
    decoder_ : EEGDecoder
        The trained decoder at its best epoch.
    """

    def __init__(self, n_filters: Sequence[int] = (8, 16, 32),
                 kernel_time: Sequence[int] = (5, 3, 3), pool_time: Sequence[int] = (2, 2, 2),
                 hidden: Sequence[int] = (64,), dropout: float = 0.5, max_epochs: int = 40,
                 batch_size: int = 32, lr: float = 3e-3, weight_decay: float = 1e-2,
                 val_fraction: float = 0.2, random_state: int = 0) -> None:
        self.n_filters = n_filters
        self.kernel_time = kernel_time
        self.pool_time = pool_time
        self.hidden = hidden
        self.dropout = dropout
        self.max_epochs = max_epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.val_fraction = val_fraction
        self.random_state = random_state

    @staticmethod
    def _maps(X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float32)
        if X.ndim == 2:
            return X[:, None, :]
        if X.ndim != 3:
            raise ValueError(f"CNNClassifier expects (n, L, T) maps or (n, k) features, got "
                             f"{X.shape}")
        return X

    def _loader(self, X: np.ndarray, y: np.ndarray, shuffle: bool) -> DataLoader:
        gen = torch.Generator().manual_seed(self.random_state)
        return DataLoader(TensorDataset(torch.from_numpy(X), torch.from_numpy(y)),
                          batch_size=self.batch_size, shuffle=shuffle, generator=gen)

    def fit(self, X: np.ndarray, y: np.ndarray) -> CNNClassifier:
        X = self._maps(X)
        self.classes_, y_idx = np.unique(y, return_inverse=True)
        L.seed_everything(self.random_state, workers=True, verbose=False)
        fit, val = split_validation(np.arange(len(X)), y_idx, self.val_fraction,
                                    self.random_state)
        projection = IdentityProjection().fit(X[fit])
        decoder = EEGDecoder(
            ch_names=[f"feature{i}" for i in range(X.shape[1])],
            class_names=[str(c) for c in self.classes_], sfreq=1.0, n_times=X.shape[2],
            n_components=X.shape[1],
            net={"n_filters": list(self.n_filters), "kernel_time": list(self.kernel_time),
                 "pool_time": list(self.pool_time), "hidden": list(self.hidden),
                 "dropout": self.dropout},
            optimizer=partial(torch.optim.AdamW, lr=self.lr, weight_decay=self.weight_decay))
        decoder.set_projection(projection.filters_, projection.offset_)
        y_idx = y_idx.astype(np.int64)
        with tempfile.TemporaryDirectory() as tmp:
            best = ModelCheckpoint(dirpath=tmp, monitor="val_loss", mode="min", save_top_k=1)
            trainer = L.Trainer(max_epochs=self.max_epochs, accelerator="cpu", devices=1,
                                logger=False, callbacks=[best], enable_progress_bar=False,
                                enable_model_summary=False, num_sanity_val_steps=0,
                                deterministic=True)
            trainer.fit(decoder, self._loader(X[fit], y_idx[fit], True),
                        self._loader(X[val], y_idx[val], False))
            state = torch.load(best.best_model_path, map_location="cpu", weights_only=False)
        decoder.load_state_dict(state["state_dict"])
        self.decoder_ = decoder.eval()
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.decoder_.predict_proba(self._maps(X)).numpy()

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]
