"""braindecode networks (ShallowFBCSPNet, EEGNet, ...) behind the scikit-learn interface, for
the reference rows of the comparison tables (not in the thesis).

braindecode is an optional dependency (``pip install -e '.[reference]'``). Only its model
classes are used; they are trained here by a plain torch loop, so the budget is explicit and
the same in every row: AdamW with cosine-annealed learning rate, cross-entropy, shuffled
mini-batches, early stopping on a stratified validation share of the training trials (the
epoch of lowest validation loss is kept), everything seeded by ``random_state``.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin
from torch import nn
from torch.nn import functional as F

from eegnets.splits import split_validation


def braindecode_model(name: str, n_chans: int, n_outputs: int, n_times: int, sfreq_hz: float,
                      **params) -> nn.Module:
    """An untrained ``braindecode.models.<name>`` with braindecode's common signature.

    Parameters
    ----------
    name : str
        A network class of ``braindecode.models`` (``ShallowFBCSPNet``, ``EEGNet``, ...).
    n_chans, n_outputs, n_times : int
        Channels, classes and samples per epoch.
    sfreq_hz : float
        Sampling rate in Hz.
    **params
        Passed to the network's constructor.

    Returns
    -------
    torch.nn.Module
    """
    with warnings.catch_warnings():   # braindecode's notices about its own defaults
        warnings.simplefilter("ignore", (DeprecationWarning, FutureWarning))
        from braindecode import models

        cls = getattr(models, name, None)
        if not isinstance(cls, type) or not issubclass(cls, nn.Module):
            raise ValueError(f"model must name a network of braindecode.models (e.g. "
                             f"'ShallowFBCSPNet', 'EEGNet'), got {name!r}")
        return cls(n_chans=n_chans, n_outputs=n_outputs, n_times=n_times, sfreq=sfreq_hz,
                   **params)


class BraindecodeClassifier(ClassifierMixin, BaseEstimator):
    """A braindecode network on (n, C, T) epochs.

    Inputs are standardised per channel with the mean and standard deviation of the fitting
    trials (``mean_``, ``scale_``), so the network sees unit-scale data whatever the units.
    Training stops after ``max_epochs`` or when the validation loss has not improved for
    ``patience`` epochs. ``class_weight="balanced"`` weighs the loss by inverse class
    frequency (P300: one target per five flashes). ``model_params`` go to the network's
    constructor.

    Parameters
    ----------
    model : str
        A network of ``braindecode.models`` (:func:`braindecode_model`).
    sfreq_hz : float
        Sampling rate of the epochs in Hz.
    max_epochs, patience, batch_size : int
        Training length, early-stopping patience (epochs) and batch size.
    lr, weight_decay : float
        AdamW learning rate and weight decay.
    val_fraction : float
        Stratified fraction of the training trials used for early stopping.
    class_weight : {None, "balanced"}
        Loss weights by inverse class frequency when ``"balanced"``.
    model_params : dict, optional
        Passed to the network's constructor.
    device : str
        Torch device of training and inference.
    random_state : int
        Seed of the split, the initialisation and the batch order.

    Attributes
    ----------
    classes_ : ndarray
    mean_, scale_ : ndarray
        Per-channel standardisation of the fitting trials.
    model_ : torch.nn.Module
        The network with the weights of ``best_epoch_``.
    n_epochs_ : int
        Epochs trained.
    """

    def __init__(self, model: str = "ShallowFBCSPNet", sfreq_hz: float = 200.0,
                 max_epochs: int = 60, patience: int = 15, batch_size: int = 32,
                 lr: float = 1e-3, weight_decay: float = 1e-3, val_fraction: float = 0.2,
                 class_weight: str | None = None, model_params: dict | None = None,
                 device: str = "cpu", random_state: int = 0) -> None:
        self.model = model
        self.sfreq_hz = sfreq_hz
        self.max_epochs = max_epochs
        self.patience = patience
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.val_fraction = val_fraction
        self.class_weight = class_weight
        self.model_params = model_params
        self.device = device
        self.random_state = random_state

    def _tensor(self, X: np.ndarray) -> torch.Tensor:
        X = np.asarray(X, dtype=np.float32)
        if X.ndim != 3:
            raise ValueError(f"BraindecodeClassifier expects epochs (n, C, T), got {X.shape}")
        return torch.from_numpy((X - self.mean_) / self.scale_).to(self.device)

    def fit(self, X: np.ndarray, y: np.ndarray) -> BraindecodeClassifier:
        if self.class_weight not in (None, "balanced"):
            raise ValueError(f"class_weight must be one of None, 'balanced', got "
                             f"{self.class_weight!r}")
        X = np.asarray(X, dtype=np.float32)
        self.classes_, y_idx = np.unique(y, return_inverse=True)
        fit, val = split_validation(np.arange(len(X)), y_idx, self.val_fraction,
                                    self.random_state)
        self.mean_ = X[fit].mean(axis=(0, 2), keepdims=True)[0]
        scale = X[fit].std(axis=(0, 2), keepdims=True)[0]
        self.scale_ = np.where(scale > 0, scale, 1.0).astype(np.float32)
        x = self._tensor(X)
        target = torch.as_tensor(y_idx, dtype=torch.long, device=self.device)
        counts = np.bincount(y_idx[fit], minlength=len(self.classes_))
        weight = (torch.as_tensor(len(fit) / (len(counts) * np.maximum(counts, 1)),
                                  dtype=torch.float32, device=self.device)
                  if self.class_weight == "balanced" else None)
        torch.manual_seed(self.random_state)
        net = braindecode_model(self.model, X.shape[1], len(self.classes_), X.shape[2],
                                self.sfreq_hz, **(self.model_params or {})).to(self.device)
        opt = torch.optim.AdamW(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        schedule = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=self.max_epochs)
        gen = torch.Generator().manual_seed(self.random_state)
        fit_t, val_t = torch.from_numpy(fit), torch.from_numpy(val)
        best_loss, best_state, self.best_epoch_ = np.inf, None, 0
        for epoch in range(self.max_epochs):
            net.train()
            for batch in fit_t[torch.randperm(len(fit_t), generator=gen)].split(
                    self.batch_size):
                opt.zero_grad()
                F.cross_entropy(net(x[batch]), target[batch], weight=weight).backward()
                opt.step()
            schedule.step()
            net.eval()
            with torch.no_grad():
                val_loss = F.cross_entropy(net(x[val_t]), target[val_t], weight=weight).item()
            if val_loss < best_loss:
                best_loss, best_state, self.best_epoch_ = val_loss, copy.deepcopy(
                    net.state_dict()), epoch
            elif epoch - self.best_epoch_ >= self.patience:
                break
        net.load_state_dict(best_state)
        self.model_, self.n_epochs_ = net.eval(), epoch + 1
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return torch.cat([F.softmax(self.model_(x), -1) for x in
                              self._tensor(X).split(256)]).cpu().numpy()

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]
