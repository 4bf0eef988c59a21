"""The optimiser and learning-rate schedule of the grasp detectors (thesis 4.6.3), shared by
OOGNet, Mask R-CNN and the Table 4.4 Faster R-CNN so that all train with one recipe.

A ``model.optimizer`` node holds ``name`` and the optimiser's fields
(:func:`bcirun.optim.make_optimizer`) plus the schedule's ``warmup_iters``, ``lr_step_iters``
and ``lr_gamma``; ``optimizer_and_schedule(params, **node)`` reads it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import torch
from torch import Tensor

from bcirun.optim import check_optimizer, make_optimizer


def check_schedule(warmup_iters: int, lr_step_iters: int | None) -> None:
    """Raise ``ValueError`` unless ``warmup_iters >= 0`` and ``lr_step_iters`` is ``None`` or
    ``>= 1``."""
    if warmup_iters < 0 or (lr_step_iters is not None and lr_step_iters < 1):
        raise ValueError(f"need model.optimizer.warmup_iters >= 0 and lr_step_iters >= 1, got "
                         f"{warmup_iters}, {lr_step_iters}")


def check_recipe(name: str, lr: float, momentum: float = 0.0, weight_decay: float = 0.0,
                 warmup_iters: int = 0, lr_step_iters: int | None = None,
                 lr_gamma: float = 0.1) -> None:
    """Raise before training what :func:`optimizer_and_schedule` would refuse: an unknown
    optimiser, ``lr <= 0``, a bad schedule, or (``TypeError``) a field it does not take."""
    check_optimizer(name, lr)
    check_schedule(warmup_iters, lr_step_iters)


def optimizer_and_schedule(params: Iterable[Tensor], name: str, lr: float,
                           momentum: float = 0.0, weight_decay: float = 0.0,
                           warmup_iters: int = 0, lr_step_iters: int | None = None,
                           lr_gamma: float = 0.1,
                           ) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LambdaLR]:
    """The optimiser ``name`` (4.6.3: SGD with ``momentum``; or AdamW) and its per-step schedule.

    Parameters
    ----------
    params : iterable of Tensor
        The trained parameters.
    name, lr, momentum, weight_decay
        The optimiser, see :func:`bcirun.optim.make_optimizer`.
    warmup_iters : int
        Steps of a linear warm-up from ``lr / (warmup_iters + 1)`` to ``lr``.
    lr_step_iters : int or None
        The rate is multiplied by ``lr_gamma`` every ``lr_step_iters`` steps (4.6.3: "we divide
        the learning rate by 10 every 10000 iterations"); ``None``: never.
    lr_gamma : float
        The factor of each step.

    Returns
    -------
    optimizer : torch.optim.Optimizer
    scheduler : torch.optim.lr_scheduler.LambdaLR
        To be stepped once per optimiser step.
    """
    check_schedule(warmup_iters, lr_step_iters)
    optimizer = make_optimizer(params, name, lr, weight_decay=weight_decay, momentum=momentum)
    step = lr_step_iters or math.inf
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda i: min(1.0, (i + 1) / (warmup_iters + 1)) * lr_gamma ** (i // step))
    return optimizer, scheduler
