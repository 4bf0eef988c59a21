"""The Lightning module of a detector: training losses, evaluation over a validation or test
epoch, and the optimiser of :mod:`oognet.optim`. OOGNet and Mask R-CNN subclass it with their
losses, their (truth, prediction) pairs and their scores.

Under DDP (``trainer=ddp``) each rank evaluates a share of the validation or test images; the
pairs of all ranks are gathered in the dataset's order, without the images
``DistributedSampler`` repeats to even out the shares, so that every rank scores the whole set
and picks the same best checkpoint."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import lightning as L
from torch import Tensor, nn

from bcirun.distributed import gather_in_dataset_order
from oognet.data.dataset import Sample
from oognet.optim import check_recipe, optimizer_and_schedule

Batch = Sequence[Sample]


class DetectorModule(L.LightningModule):
    """Trains ``model`` on the sum of its losses and scores it after each validation or test
    epoch; subclasses define :meth:`losses`, :meth:`pairs` and :meth:`scores`.

    ``optimizer``: a ``model.optimizer`` config node as a dict (``name`` and the fields of
    :func:`oognet.optim.optimizer_and_schedule`), checked here; the schedule steps once per
    optimiser step. ``run_config`` (the resolved run config) and the subclass' own arguments
    are stored in the hyper-parameters of every Lightning checkpoint. Training losses are
    logged as ``<loss_prefix>/<name>``, the scores as ``val_<name>`` / ``test_<name>``. After a
    validation or test epoch, ``evaluation`` holds the evaluator's report.
    """

    loss_prefix = "train"

    def __init__(self, model: nn.Module, optimizer: Mapping[str, Any],
                 run_config: dict[str, Any] | None = None) -> None:
        super().__init__()
        check_recipe(**optimizer)
        # Lightning collects the arguments of every __init__ up the class chain (stage, ...).
        self.save_hyperparameters(ignore=["model"])
        self.model = model
        self._pairs: list[tuple[Any, Any]] = []
        self.evaluation: Any = None

    def losses(self, batch: Batch) -> dict[str, Tensor]:
        """The model's training losses on ``batch``."""
        raise NotImplementedError

    def pairs(self, batch: Batch) -> list[tuple[Any, Any]]:
        """(ground truth, prediction) of each image of ``batch``, in the evaluator's types."""
        raise NotImplementedError

    def scores(self, pairs: Sequence[tuple[Any, Any]]) -> tuple[Any, dict[str, float]]:
        """The evaluator's report on ``pairs`` and the numbers to log from it."""
        raise NotImplementedError

    def trainable_parameters(self) -> Iterator[nn.Parameter]:
        """What the optimiser updates: the parameters that require gradients."""
        return (p for p in self.model.parameters() if p.requires_grad)

    def training_step(self, batch: Batch, batch_idx: int) -> Tensor:
        losses = self.losses(batch)
        loss = sum(losses.values())
        n = len(batch)
        self.log_dict({f"{self.loss_prefix}/{k}": v for k, v in losses.items()}, batch_size=n)
        self.log(f"{self.loss_prefix}/loss", loss, prog_bar=True, batch_size=n)
        self.log("lr", self.optimizers().param_groups[0]["lr"], batch_size=n)
        return loss

    def validation_step(self, batch: Batch, batch_idx: int) -> None:
        self._pairs.extend(self.pairs(batch))

    def test_step(self, batch: Batch, batch_idx: int) -> None:
        self._pairs.extend(self.pairs(batch))

    def _evaluate(self, prefix: str) -> None:
        loader = (self.trainer.val_dataloaders if prefix == "val"
                  else self.trainer.test_dataloaders)
        pairs, self._pairs = gather_in_dataset_order(self._pairs, loader), []
        self.evaluation, logged = self.scores(pairs)
        # Every rank scored the same gathered pairs; sync_dist only tells Lightning so (the
        # mean of equal values), and the checkpoint callback sees one value on every rank.
        self.log_dict({f"{prefix}_{k}": v for k, v in logged.items()}, sync_dist=True)

    def on_validation_epoch_end(self) -> None:
        self._evaluate("val")

    def on_test_epoch_end(self) -> None:
        self._evaluate("test")

    def configure_optimizers(self) -> dict[str, Any]:
        optimizer, scheduler = optimizer_and_schedule(list(self.trainable_parameters()),
                                                      **self.hparams.optimizer)
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}
