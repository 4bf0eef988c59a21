"""The Mask R-CNN file: model config, class names, run config and weights in one
``torch.save`` payload, written atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from torchvision.models.detection import MaskRCNN

from bcirun.files import atomic_write
from oognet.detection.model import maskrcnn
from oognet.model.export import load_torch_file

CHECKPOINT_FORMAT = "oognet-maskrcnn/1"


def save_maskrcnn(model: MaskRCNN, path: str | os.PathLike[str],
                  run_config: dict[str, Any] | None = None) -> Path:
    """Write ``model`` (built by :func:`~oognet.detection.model.maskrcnn`), its config,
    class names and the resolved ``run_config`` to ``path`` atomically."""
    config = getattr(model, "config", None)
    if not isinstance(model, MaskRCNN) or not config:
        raise TypeError("model must be a MaskRCNN built by oognet.detection.maskrcnn()")
    payload = {"format": CHECKPOINT_FORMAT, "config": config,
               "class_names": config["class_names"], "run_config": run_config,
               "state_dict": model.state_dict()}
    return atomic_write(path, lambda tmp: torch.save(payload, tmp))


def load_maskrcnn(path: str | os.PathLike[str],
                  map_location: str | torch.device = "cpu") -> MaskRCNN:
    """The model saved by :func:`save_maskrcnn`, in eval mode (no weights file needed).

    Parameters
    ----------
    path : str or PathLike
        The file.
    map_location : str or torch.device
        Where the tensors are loaded.

    Returns
    -------
    MaskRCNN
        Rebuilt by :func:`~oognet.detection.model.maskrcnn` from the stored config.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    payload = load_torch_file(path, map_location)
    fmt = payload.get("format") if isinstance(payload, dict) else None
    if fmt != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not a Mask R-CNN checkpoint (format {fmt!r}, expected "
                         f"{CHECKPOINT_FORMAT!r})")
    model = maskrcnn(**payload["config"], pretrained=False)
    model.load_state_dict(payload["state_dict"])
    return model.eval()
