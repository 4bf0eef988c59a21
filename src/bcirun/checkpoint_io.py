"""Lightning's checkpoint writer, made atomic with :func:`bcirun.files.atomic_write`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lightning.pytorch.plugins.io import TorchCheckpointIO

from bcirun.files import atomic_write


class AtomicCheckpointIO(TorchCheckpointIO):
    """Saves each checkpoint to a temporary file and renames it, so an interrupted save never
    leaves a truncated ``.ckpt`` behind."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path: str | Path,
                        storage_options: Any | None = None) -> None:
        atomic_write(path, lambda p: super(AtomicCheckpointIO, self).save_checkpoint(
            checkpoint, p, storage_options))
