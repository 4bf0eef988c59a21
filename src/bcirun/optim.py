"""Optimisers named in configs: one factory for every ``optimizer:`` node of ``configs/model``
(``name`` plus that optimiser's fields), so that EEG decoders and grasp detectors read their
optimiser the same way."""

from __future__ import annotations

from collections.abc import Iterable

import torch

OPTIMIZERS = ("sgd", "adamw")


def check_optimizer(name: str, lr: float) -> None:
    """Raise ``ValueError`` naming the config field unless ``name`` is one of
    :data:`OPTIMIZERS` and ``lr > 0`` (before any parameter exists to optimise)."""
    if name not in OPTIMIZERS:
        raise ValueError(f"model.optimizer.name must be one of {OPTIMIZERS}, got {name!r}")
    if not lr > 0:
        raise ValueError(f"model.optimizer.lr must be > 0, got {lr}")


def make_optimizer(params: Iterable[torch.Tensor], name: str, lr: float,
                   weight_decay: float = 0.0, momentum: float = 0.0) -> torch.optim.Optimizer:
    """The optimiser ``name`` over ``params``.

    Parameters
    ----------
    params : iterable of Tensor
        The parameters to optimise.
    name : {"sgd", "adamw"}
        ``torch.optim.SGD`` or ``torch.optim.AdamW`` (torch's defaults for everything not
        listed here).
    lr : float
        Learning rate, > 0.
    weight_decay : float
        L2 penalty (SGD) or decoupled weight decay (AdamW).
    momentum : float
        SGD's momentum; AdamW has none and ignores it, so a config can switch ``name``
        without deleting the field.

    Returns
    -------
    torch.optim.Optimizer
    """
    check_optimizer(name, lr)
    if name == "sgd":
        return torch.optim.SGD(params, lr=lr, momentum=momentum, weight_decay=weight_decay)
    return torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
