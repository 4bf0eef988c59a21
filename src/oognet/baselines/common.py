"""What every dense grasp baseline of Table 4.4 (thesis 4.7.3) shares: the model interface,
input builders for the RGB / RGD / RGB-D modalities, and one seeded training loop.

Shapes: ``N`` images, ``C`` input channels, ``S`` the square input side (px), ``H x W`` the
stored image, ``G`` grasps of an image. A grasp is ``(x, y, w, h, θ)``: centre, opening and
plate height in pixels, θ in radians (:mod:`oognet.metrics.rectangle`).

Inputs are *letterboxed*: the image is scaled uniformly by ``s = S / max(H, W)`` and padded
with zeros on the right and bottom to ``S x S``. A uniform scale keeps a rotated rectangle a
rectangle with the same θ (stretching 640 x 480 to a square would shear it), so grasps map
between image and input by multiplying ``x, y, w, h`` by ``s``. Pixel values are floats in
[0, 1]; each model normalises them itself.

Modalities (4.7.3): ``"rgb"``; ``"rgd"``, the RGB image with blue replaced by depth (the
3-channel input of FCGN-style models, after Redmon & Angelova 2015); ``"rgbd"``, 4 channels
(GR-ConvNet, Kumra et al. 2020). Depth is the 4.6.2 representation OOGNet also sees (holes
0, scaled to 0-255 by the image's largest depth), one channel of ``sample["depth3"]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Protocol, runtime_checkable

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset

from bcirun.progress import progress_bar
from oognet.data.datamodule import collate
from oognet.data.dataset import Sample
from oognet.model.backbone import RESNET_WEIGHT_FILES

MODALITIES: dict[str, int] = {"rgb": 3, "rgd": 3, "rgbd": 4}  # name -> input channels C

@runtime_checkable
class GraspModel(Protocol):
    """A dense grasp detector (GR-ConvNet, FCGN): images in, scored grasp rectangles out.

    Implementations are :class:`torch.nn.Module` s. ``images`` is ``(N, C, S, S)`` float in
    [0, 1] (see the module docstring); grasps are in input-image pixels, θ in radians.
    ``predict`` is called in eval mode under :func:`torch.no_grad` by :func:`predict_grasps`.
    """

    def loss(self, images: Tensor, grasps: list[Tensor]) -> dict[str, Tensor]:
        """Named scalar losses for ground-truth grasps ``grasps[i]`` ``(G_i, 5)`` of image i;
        the training loop minimises their sum."""
        ...

    def predict(self, images: Tensor) -> list[tuple[Tensor, Tensor]]:
        """Per image: grasps ``(G, 5)`` and confidence scores ``(G,)`` in [0, 1]."""
        ...


def check_modality(modality: str) -> int:
    """Number of input channels of ``modality``; unknown names raise."""
    if modality not in MODALITIES:
        raise ValueError(f"modality must be one of {tuple(MODALITIES)}, got {modality!r}")
    return MODALITIES[modality]


def letterbox_scale(height: int, width: int, input_size: int) -> float:
    """The uniform factor ``s = S / max(H, W)`` from image pixels to input pixels."""
    if input_size < 1:
        raise ValueError(f"input_size must be >= 1 px, got {input_size}")
    return input_size / max(height, width)


def build_input(sample: Sample, modality: str, input_size: int,
                device: torch.device | str | None = None) -> tuple[Tensor, float]:
    """One sample -> letterboxed ``(C, S, S)`` float input in [0, 1] and its scale ``s``.

    Resizing runs on ``device`` (bilinear with antialiasing), so that it counts as the
    model's pre-processing when timed.
    """
    check_modality(modality)
    rgb, depth = sample["rgb"], sample["depth3"][:1]
    planes = {"rgb": [rgb], "rgd": [rgb[:2], depth], "rgbd": [rgb, depth]}[modality]
    x = torch.cat([p.to(device) for p in planes]).float() / 255
    h, w = x.shape[1:]
    scale = letterbox_scale(h, w, input_size)
    nh, nw = min(input_size, round(h * scale)), min(input_size, round(w * scale))
    resized = F.interpolate(x[None], size=(nh, nw), mode="bilinear", align_corners=False,
                            antialias=True)[0]
    out = x.new_zeros((x.shape[0], input_size, input_size))
    out[:, :nh, :nw] = resized
    return out, scale


def build_batch(samples: Sequence[Sample], modality: str, input_size: int,
                device: torch.device | str | None = None) -> tuple[Tensor, list[float]]:
    """Samples -> ``(N, C, S, S)`` inputs and each image's scale ``s``."""
    built = [build_input(s, modality, input_size, device) for s in samples]
    return torch.stack([b[0] for b in built]), [b[1] for b in built]


def scale_grasps(grasps: Tensor, factor: float) -> Tensor:
    """Grasps ``(G, 5)`` under a uniform scale: ``x, y, w, h`` times ``factor``, θ unchanged."""
    out = grasps.clone().float()
    out[:, :4] *= factor
    return out


def model_device(model: nn.Module) -> torch.device:
    """The device of the model's first parameter (CPU for a model without parameters)."""
    return next((p.device for p in model.parameters()), torch.device("cpu"))


def predict_grasps(model: GraspModel, samples: Sequence[Sample], modality: str,
                   input_size: int) -> list[tuple[Tensor, Tensor]]:
    """Scored grasps ``(G, 5)``, ``(G,)`` per sample, in the stored image's pixels (on CPU).

    Includes the pre-processing (letterbox) and the model's post-processing, as timed in
    Table 4.4.
    """
    if not isinstance(model, nn.Module):
        raise TypeError(f"model must be a torch.nn.Module, got {type(model).__name__}")
    model.eval()
    with torch.no_grad():
        images, scales = build_batch(samples, modality, input_size, model_device(model))
        out = model.predict(images)
    return [(scale_grasps(g.cpu(), 1 / s), c.cpu()) for (g, c), s in zip(out, scales,
                                                                        strict=True)]


def train_grasp_model(model: GraspModel, dataset: Dataset[Sample], modality: str,
                      input_size: int, epochs: int, lr: float, batch_size: int, seed: int,
                      progress: bool = True, num_workers: int = 0) -> list[float]:
    """Train any :class:`GraspModel` with Adam on ``dataset``; returns the per-epoch mean loss.

    Adam at ``lr`` is GR-ConvNet's optimiser (Kumra et al. 2020); every dense baseline uses it
    so that the models differ only in architecture and loss. The data order and the random
    draws of the dataset's transform (e.g. :class:`oognet.data.augment.GraspAugment`, the
    augmentation of 4.6.2) follow ``seed``; ``num_workers`` loader processes prepare batches
    while the model trains. Grasps are the un-affiliated ground truth of all objects: the
    dense models know nothing of objects.
    """
    if not isinstance(model, nn.Module):
        raise TypeError(f"model must be a torch.nn.Module, got {type(model).__name__}")
    if epochs < 1 or batch_size < 1 or lr <= 0:
        raise ValueError(f"need epochs >= 1, batch_size >= 1, lr > 0; got {epochs}, "
                         f"{batch_size}, {lr}")
    check_modality(modality)
    torch.manual_seed(seed)
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, collate_fn=collate,
                        num_workers=num_workers, generator=torch.Generator().manual_seed(seed))
    device = model_device(model)

    def batch_loss(batch: list[Sample]) -> Tensor:
        images, scales = build_batch(batch, modality, input_size, device)
        grasps = [scale_grasps(s["target"]["grasps"], sc).to(device)
                  for s, sc in zip(batch, scales, strict=True)]
        return sum(model.loss(images, grasps).values())

    return fit_epochs(model, loader, batch_loss, torch.optim.Adam(model.parameters(), lr=lr),
                      epochs, type(model).__name__, progress)


def fit_epochs(model: nn.Module, loader: Iterable[list[Sample]],
               batch_loss: Callable[[list[Sample]], Tensor], optimizer: torch.optim.Optimizer,
               epochs: int, name: str, progress: bool = True,
               schedule: torch.optim.lr_scheduler.LRScheduler | None = None) -> list[float]:
    """The training loop of every Table 4.4 baseline: ``epochs`` passes over ``loader``, one
    optimiser (and ``schedule``) step per batch; stops on a non-finite loss naming ``name``.
    Returns the per-epoch mean loss per sample and leaves ``model`` in eval mode."""
    model.train()
    history: list[float] = []
    bar = progress_bar(range(epochs), enabled=progress, desc=name)
    for _ in bar:
        total, n = 0.0, 0
        for batch in loader:
            loss = batch_loss(batch)
            if not math.isfinite(float(loss.detach())):
                raise FloatingPointError(f"{name}: non-finite loss {loss}")
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            if schedule is not None:
                schedule.step()
            total, n = total + float(loss.detach()) * len(batch), n + len(batch)
        history.append(total / n)
        bar.set_postfix(loss=f"{history[-1]:.4f}")
    model.eval()
    return history


__all__ = ["GraspModel", "MODALITIES", "RESNET_WEIGHT_FILES", "build_batch", "build_input",
           "check_modality", "fit_epochs", "letterbox_scale", "model_device", "predict_grasps",
           "scale_grasps", "train_grasp_model"]
