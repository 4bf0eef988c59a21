"""The trainable decoder: a fixed spatial projection (CSP, PCA or identity, fitted on the
training data, eqs. 4.1-4.2) followed by the CNN of Fig. 4.2, as one Lightning module.

Its input is preprocessed epochs of the named channels, ``(N, C, T)`` in volts; the
projection is stored as buffers, so a checkpoint alone reproduces the decoder online.
Motor imagery rejects a trial ("no MI", 4.3.1.3) when no class probability exceeds
``reject_threshold`` (0.5 in the thesis).

Under DDP (``trainer=ddp``) each rank sees a share of every loader: the epoch losses are
averaged over the ranks, and the test decisions of all ranks are gathered in the order of the
test set, without the trials ``DistributedSampler`` repeats to even out the shares, so that
every rank holds the one confusion matrix of the whole test set.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import lightning as L
import numpy as np
import torch
from torch.nn import functional as F

from bcirun.distributed import gather_in_dataset_order
from eegnets.metrics import REJECTED, confusion_matrix, scores_from_confusion, single_trial_seconds
from eegnets.models import EEGCNN


class EEGDecoder(L.LightningModule):
    """Projection + CNN. ``n_components`` is the projection's output size L.

    Parameters
    ----------
    ch_names, class_names : sequence of str
        The input channels (C) and the classes.
    sfreq : float
        Sampling rate in Hz.
    n_times : int
        Samples per epoch (T).
    n_components : int
        Rows of the spatial projection (L); the projection starts as the identity and is set
        by :meth:`set_projection`.
    net : dict, optional
        Keyword arguments of :class:`eegnets.models.EEGCNN`.
    optimizer : callable, optional
        ``optimizer(parameters)``; default AdamW (lr 1e-3, weight decay 1e-2).
    reject_threshold : float, optional
        Highest softmax probability at or below which a trial is rejected ("no MI", 4.3.1.3).
    class_weights : sequence of float, optional
        Weights of the cross-entropy loss by class.
    paradigm : dict, optional
        The epoching and filter settings, kept in the checkpoint for online use.
    """

    def __init__(self, ch_names: Sequence[str], class_names: Sequence[str], sfreq: float,
                 n_times: int, n_components: int, net: dict | None = None,
                 optimizer: Callable[..., torch.optim.Optimizer] | None = None,
                 reject_threshold: float | None = None,
                 class_weights: Sequence[float] | None = None,
                 paradigm: dict | None = None) -> None:
        super().__init__()
        self.save_hyperparameters(ignore=["optimizer"])
        self.ch_names, self.class_names = list(ch_names), list(class_names)
        n_chans = len(self.ch_names)
        self.register_buffer("filters", torch.eye(n_components, n_chans))
        self.register_buffer("offset", torch.zeros(n_components))
        weights = torch.ones(len(self.class_names)) if class_weights is None else torch.tensor(
            class_weights, dtype=torch.float32)
        self.register_buffer("class_weights", weights)
        self.net = EEGCNN(n_chans=n_components, n_outputs=len(self.class_names),
                          n_times=n_times, **(net or {}))
        self._optimizer = optimizer
        # (decision, true class, last class' probability) per test trial
        self._test_outputs: list[tuple[int, int, float]] = []
        self.test_confusion_: np.ndarray | None = None
        self.test_true_: np.ndarray | None = None  # test classes, dataset order
        self.test_target_prob_: np.ndarray | None = None  # the last class' probability

    def set_projection(self, filters: np.ndarray, offset: np.ndarray) -> None:
        """Install a fitted (L, C) spatial filter matrix and (L,) offset."""
        if filters.shape != tuple(self.filters.shape) or offset.shape != tuple(self.offset.shape):
            raise ValueError(f"projection must be {tuple(self.filters.shape)} and "
                             f"{tuple(self.offset.shape)}, got {filters.shape}, {offset.shape}")
        self.filters.copy_(torch.as_tensor(filters, dtype=torch.float32))
        self.offset.copy_(torch.as_tensor(offset, dtype=torch.float32))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C, T) epochs -> (N, K) logits."""
        if x.ndim != 3 or x.shape[1] != len(self.ch_names) or x.shape[2] != self.net.n_times:
            raise ValueError(f"decoder expects epochs of shape (N, {len(self.ch_names)}, "
                             f"{self.net.n_times}) for channels {self.ch_names}, got "
                             f"{tuple(x.shape)}")
        z = torch.einsum("lc,nct->nlt", self.filters, x) + self.offset[None, :, None]
        return self.net(z)

    @torch.inference_mode()
    def predict_proba(self, x: torch.Tensor | np.ndarray) -> torch.Tensor:
        """(N, C, T) -> (N, K) class probabilities (eval mode, no gradients). A decoder in
        training mode is switched to eval mode for the call and back; one already in eval
        mode is not touched (``eval()`` walks every submodule, about 0.1 ms, a tenth of a
        single-trial decision)."""
        was_training = self.training
        if was_training:
            self.eval()
        probs = F.softmax(self(torch.as_tensor(x, dtype=torch.float32, device=self.device)), -1)
        if was_training:
            self.train()
        return probs

    def decide(self, probs: torch.Tensor) -> torch.Tensor:
        """Class index per trial, or ``REJECTED`` where max probability <= reject_threshold."""
        conf, label = probs.max(dim=-1)
        threshold = self.hparams.reject_threshold
        if threshold is not None:
            label = torch.where(conf > threshold, label, torch.full_like(label, REJECTED))
        return label

    def _step(self, batch: tuple[torch.Tensor, torch.Tensor], stage: str) -> torch.Tensor:
        x, y = batch
        logits = self(x)
        loss = F.cross_entropy(logits, y, weight=self.class_weights)
        acc = (logits.argmax(-1) == y).float().mean()
        # sync_dist: under DDP the epoch means are averaged over the ranks, so that every rank
        # picks the same best checkpoint by val_loss.
        self.log_dict({f"{stage}_loss": loss, f"{stage}_acc": acc}, prog_bar=stage == "val",
                      on_epoch=True, on_step=False, batch_size=len(y), sync_dist=True)
        return loss

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int
                      ) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        self._step(batch, "val")

    def on_test_epoch_start(self) -> None:
        self._test_outputs = []

    def test_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> None:
        x, y = batch
        probs = F.softmax(self(x), -1)
        pred = self.decide(probs)
        self._test_outputs.extend(zip(pred.tolist(), y.tolist(), probs[:, -1].tolist(),
                                      strict=True))

    def on_test_epoch_end(self) -> None:
        outputs = gather_in_dataset_order(self._test_outputs, self.trainer.test_dataloaders)
        pred = np.array([o[0] for o in outputs], dtype=np.int64)
        true = np.array([o[1] for o in outputs], dtype=np.int64)
        self.test_true_ = true
        self.test_target_prob_ = np.array([o[2] for o in outputs], dtype=float)
        self.test_confusion_ = confusion_matrix(true, pred, len(self.class_names))
        scores = scores_from_confusion(self.test_confusion_)
        # Every rank computed the same scores from the gathered trials; sync_dist only tells
        # Lightning so (the mean of equal values).
        self.log_dict({f"test_{k}": v for k, v in scores.as_dict().items()}, sync_dist=True)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        if self._optimizer is None:
            return torch.optim.AdamW(self.parameters(), lr=1e-3, weight_decay=1e-2)
        return self._optimizer(self.parameters())


def inference_time_s(decoder: EEGDecoder, X: np.ndarray, n_trials: int = 20) -> float:
    """Median seconds to decode one trial (projection + CNN + softmax), one trial at a
    time as the online system does; the "CT"/"Time(s)" row of Table 4.2."""
    return single_trial_seconds(decoder.predict_proba,
                                torch.as_tensor(X[:n_trials], dtype=torch.float32), n_trials)
