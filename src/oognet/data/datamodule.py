"""LightningDataModule with the thesis' random 4:1 train/test split (4.6.3), fixed by seed."""

from __future__ import annotations

import os
from typing import Any

import lightning as L
import torch
from torch.utils.data import DataLoader

from oognet.data.augment import AugmentConfig, GraspAugment
from oognet.data.dataset import GraspDataset, Sample
from oognet.data.format import load_annotations


def split_image_ids(image_ids: list[int], seed: int,
                    train_fraction: float = 0.8) -> tuple[list[int], list[int]]:
    """Random split of image ids into train/test, 4:1 by default (4.6.3); same seed, same split.

    Split by image, so that no scene is in both parts.
    """
    if not 0 < train_fraction < 1:
        raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction}")
    order = torch.randperm(len(image_ids), generator=torch.Generator().manual_seed(seed))
    n_train = round(train_fraction * len(image_ids))
    ids = [image_ids[i] for i in order.tolist()]
    return sorted(ids[:n_train]), sorted(ids[n_train:])


def collate(batch: list[Sample]) -> tuple[list[Sample], ...]:
    """Detection-style collate: a tuple of samples (images differ in their object counts)."""
    return tuple(batch)


class GraspDataModule(L.LightningDataModule):
    """Train (augmented, 4.6.2) and test loaders over one dataset folder."""

    def __init__(self, root: str | os.PathLike[str], batch_size: int = 16, seed: int = 0,
                 train_fraction: float = 0.8, augment: AugmentConfig | None = None,
                 num_workers: int = 0) -> None:
        super().__init__()
        self.root, self.batch_size, self.seed = root, batch_size, seed
        self.train_fraction, self.num_workers = train_fraction, num_workers
        self.augment = augment
        self.train_set: GraspDataset | None = None
        self.test_set: GraspDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        ids = [im["id"] for im in load_annotations(self.root)["images"]]
        train_ids, test_ids = split_image_ids(ids, self.seed, self.train_fraction)
        aug = GraspAugment(self.augment, seed=self.seed) if self.augment is not None else None
        self.train_set = GraspDataset(self.root, train_ids, transform=aug)
        self.test_set = GraspDataset(self.root, test_ids)

    def _loader(self, ds: GraspDataset | None, shuffle: bool) -> DataLoader[Any]:
        if ds is None:
            raise RuntimeError("call setup() first")
        return DataLoader(ds, batch_size=self.batch_size, shuffle=shuffle, collate_fn=collate,
                          num_workers=self.num_workers,
                          generator=torch.Generator().manual_seed(self.seed))

    def train_dataloader(self) -> DataLoader[Any]:
        return self._loader(self.train_set, shuffle=True)

    def val_dataloader(self) -> DataLoader[Any]:
        return self._loader(self.test_set, shuffle=False)

    def test_dataloader(self) -> DataLoader[Any]:
        return self._loader(self.test_set, shuffle=False)
