"""Checkpoint export and loading of OOGNet: weights, target normalisation statistics (buffers
of the ROI heads, 4.4.3), class names and the resolved factory config in one file.

The file is written to a temporary sibling and renamed into place (``os.replace``), so a crash
never leaves a half-written checkpoint under the final name.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import torch

from oognet.model.model import OOGNet, oognet

CHECKPOINT_FORMAT = "oognet-checkpoint/1"


def save_oognet(model: OOGNet, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` (state dict incl. normalisation buffers) and its config to ``path``."""
    if not isinstance(model, OOGNet):
        raise TypeError(f"model must be an OOGNet, got {type(model).__name__}")
    if not model.config:
        raise ValueError("model has no config; build it with oognet.model.oognet()")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": CHECKPOINT_FORMAT, "config": model.config,
               "state_dict": model.state_dict()}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(payload, f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_oognet(path: str | os.PathLike[str], map_location: str | torch.device = "cpu",
                ) -> OOGNet:
    """Rebuild the model saved by :func:`save_oognet`, in eval mode. No ResNet weights file is
    needed: every weight comes from the checkpoint."""
    payload = torch.load(Path(path), map_location=map_location, weights_only=True)
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not an OOGNet checkpoint ({CHECKPOINT_FORMAT})")
    model = oognet(**payload["config"], pretrained=False)
    model.load_state_dict(payload["state_dict"])
    return model.eval()
