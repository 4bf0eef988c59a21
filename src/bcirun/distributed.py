"""Evaluation outputs gathered across DDP ranks (``trainer=ddp``): every rank scores the
whole evaluation set, each sample once, in the dataset's order."""

from __future__ import annotations

from itertools import zip_longest
from typing import Any

from torch import distributed as dist
from torch.utils.data import DistributedSampler


def gather_in_dataset_order(local: list[Any], loader: Any) -> list[Any]:
    """Per-sample outputs of every DDP rank, in ``loader``'s dataset order, each sample once.

    ``DistributedSampler`` (unshuffled, as Lightning sets it for evaluation) gives rank ``r``
    the samples ``r, r + W, r + 2W, ...`` of the dataset, repeating the first ones so that all
    ``W`` ranks get as many; interleaving the ranks' outputs restores the dataset order and
    cutting at the dataset's length drops the repeats. Outside DDP (one process, or a loader
    without a distributed sampler) ``local`` is returned unchanged.

    Parameters
    ----------
    local : list
        This rank's outputs, one per sample, in the order its loader gave them.
    loader : DataLoader
        The loader they came from (Lightning's ``trainer.test_dataloaders``).

    Returns
    -------
    list
        The outputs of the whole dataset (every rank gets the same list).
    """
    sampler = getattr(loader, "sampler", None)
    if not (dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1
            and isinstance(sampler, DistributedSampler)):
        return local
    if sampler.shuffle:
        raise ValueError("gathering evaluation outputs needs an unshuffled DistributedSampler "
                         "(the order of the samples is lost otherwise)")
    per_rank: list[list[Any]] = [[] for _ in range(dist.get_world_size())]
    dist.all_gather_object(per_rank, local)
    missing = object()
    ordered = [item for column in zip_longest(*per_rank, fillvalue=missing)
               for item in column if item is not missing]
    return ordered[:len(sampler.dataset)]
