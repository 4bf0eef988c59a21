"""LightningDataModules with the thesis' random 4:1 train/test split (4.6.3), fixed by seed:
:class:`GraspDataModule`, and :class:`GraspTrainingData` with a validation part carved out of
the training split, which the detector runs build from ``configs/data/grasp.yaml``
(:func:`build_datamodule`).

Model selection uses the validation part (``data.val_fraction``); the 20 % test split of 4.6.3
is only used once, for the final numbers. The thesis names no validation set; this keeps the
test images unseen.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import lightning as L
import torch
from omegaconf import DictConfig, OmegaConf
from torch import Tensor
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


class GraspTrainingData(GraspDataModule):
    """:class:`GraspDataModule` (4:1 train/test split, 4.6.3) whose training split gives up
    ``val_fraction`` of its images to a validation set for checkpoint selection, optionally
    capped at ``max_train_images`` (CPU runs). Validation images are not augmented."""

    def __init__(self, root: str | os.PathLike[str], val_fraction: float = 0.1,
                 max_train_images: int | None = None, **kwargs: Any) -> None:
        super().__init__(root, **kwargs)
        if not 0 < val_fraction < 1:
            raise ValueError(f"data.val_fraction must be in (0, 1), got {val_fraction}")
        if max_train_images is not None and max_train_images < 1:
            raise ValueError(f"data.max_train_images must be >= 1 or null, got {max_train_images}")
        self.val_fraction, self.max_train_images = val_fraction, max_train_images
        self.val_set: GraspDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        super().setup(stage)
        assert self.train_set is not None
        fit_ids, val_ids = split_image_ids(self.train_set.image_ids, self.seed,
                                           1 - self.val_fraction)
        if not fit_ids or not val_ids:
            raise ValueError(f"{self.root}: {len(self.train_set)} training images are too few "
                             f"for data.val_fraction={self.val_fraction}")
        self.train_set = GraspDataset(self.root, fit_ids[:self.max_train_images],
                                      transform=self.train_set.transform)
        self.val_set = GraspDataset(self.root, val_ids)

    def val_dataloader(self) -> DataLoader[Any]:
        return self._loader(self.val_set, shuffle=False)

    def class_names(self) -> list[str]:
        """Category names in label order 1..K; raises unless the ids are exactly 1..K."""
        assert self.test_set is not None, "call setup() first"
        cats = sorted(self.test_set.categories.items())
        if [c for c, _ in cats] != list(range(1, len(cats) + 1)):
            raise ValueError(f"{self.root}/annotations.json: category ids must be 1..K, got "
                             f"{[c for c, _ in cats]}")
        return [name for _, name in cats]


def build_datamodule(cfg_data: DictConfig, seed: int) -> GraspTrainingData:
    """The datamodule of a ``configs/data/grasp*.yaml`` group.

    Parameters
    ----------
    cfg_data : DictConfig
        The ``data`` node: ``root`` (a folder with ``annotations.json``), ``train_fraction``,
        ``val_fraction``, ``max_train_images``, ``batch_size``, ``num_workers`` and
        ``augment`` (:class:`~oognet.data.augment.AugmentConfig` fields, 4.6.2; ``null``: no
        augmentation).
    seed : int
        Seeds the splits, the loaders' order and the augmentation.

    Returns
    -------
    GraspTrainingData
        Not set up yet (call ``setup("fit")``).
    """
    root = Path(cfg_data.root)
    if not (root / "annotations.json").is_file():
        raise FileNotFoundError(f"data.root={root}: no annotations.json there; render a dataset "
                                f"with scripts/make_grasp_dataset.py --out {root}")
    aug = cfg_data.get("augment")
    augment = None if aug is None else AugmentConfig(**{
        k: tuple(v) if OmegaConf.is_list(v) else v for k, v in aug.items()})
    return GraspTrainingData(root, val_fraction=cfg_data.val_fraction,
                             max_train_images=cfg_data.get("max_train_images"),
                             batch_size=cfg_data.batch_size, seed=seed,
                             train_fraction=cfg_data.train_fraction, augment=augment,
                             num_workers=cfg_data.num_workers)


def training_targets(dataset: GraspDataset) -> list[dict[str, Tensor]]:
    """Un-augmented targets of every image of ``dataset`` (for target statistics and fitted
    anchors), from its annotations without reading the images."""
    return [{k: torch.as_tensor(v) for k, v in dataset.target(i).items()}
            for i in range(len(dataset))]
