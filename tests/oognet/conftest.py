"""Shared fixtures of the grasp tests: one torch thread, a toy grasp dataset writer and the
loss around one optimiser step."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import torch

from oognet.data.format import DatasetWriter

TOY_H, TOY_W = 96, 128
TOY_COLOURS = {1: (220, 40, 40), 2: (40, 60, 220)}


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """Single-threaded torch: on the shared 2-core machine more threads only oversubscribe."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def write_boxes_dataset(root: Path, n_images: int = 10, seed: int = 0) -> Path:
    """Scenes of one or two axis-aligned boxes (class 1 red, class 2 blue) raised above a grey
    table, 96x128 px; each box has two grasps across its short side."""
    rng = np.random.default_rng(seed)
    with DatasetWriter(root, ["red_box", "blue_box"]) as w:
        for _ in range(n_images):
            rgb = np.full((TOY_H, TOY_W, 3), 120, np.uint8)
            depth = np.full((TOY_H, TOY_W), 0.9, np.float32)
            objects = []
            for label in rng.permutation([1, 2])[:rng.integers(1, 3)]:
                bw, bh = int(rng.integers(24, 40)), int(rng.integers(14, 22))
                x1 = int(rng.integers(2, TOY_W // 2 - bw)) + (TOY_W // 2 if label == 2 else 0)
                y1 = int(rng.integers(2, TOY_H - bh - 2))
                mask = np.zeros((TOY_H, TOY_W), bool)
                mask[y1:y1 + bh, x1:x1 + bw] = True
                rgb[mask] = TOY_COLOURS[int(label)]
                depth[mask] = 0.8
                cy = y1 + bh / 2
                grasps = np.array([[x1 + bw / 3, cy, bh + 6.0, 6.0, math.pi / 2],
                                   [x1 + 2 * bw / 3, cy, bh + 6.0, 6.0, math.pi / 2]])
                objects.append((int(label), mask, grasps))
            image_id = w.add_image(rgb, depth, layout="separate")
            for label, mask, grasps in objects:
                w.add_object(image_id, label, mask, grasps)
    return root


@pytest.fixture(scope="session")
def boxes_dataset() -> Callable[..., Path]:
    """:func:`write_boxes_dataset`, for tests and module-scoped fixtures."""
    return write_boxes_dataset


def losses_around_one_step(loss: Callable[[], torch.Tensor],
                           optimizer: torch.optim.Optimizer) -> tuple[torch.Tensor, torch.Tensor]:
    """The loss before and after one ``optimizer`` step on it. ``loss`` must draw the same
    samples on every call (reset the seed inside it), so only the step can change it."""
    before = loss()
    optimizer.zero_grad()
    before.backward()
    optimizer.step()
    with torch.no_grad():
        after = loss()
    return before, after


@pytest.fixture(scope="session")
def one_step() -> Callable[..., tuple[torch.Tensor, torch.Tensor]]:
    """:func:`losses_around_one_step`, for the one-step tests of each model."""
    return losses_around_one_step
