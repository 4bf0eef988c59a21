"""Which data a table was scored on: SHA-256s of a grasp dataset's annotations and of its
pixels (the same annotations can come with other renders on another CPU)."""

from __future__ import annotations

import hashlib
from pathlib import Path


def images_sha256(root: Path) -> str:
    """One SHA-256 over the names and bytes of every file in the dataset's ``rgb/`` and
    ``depth/`` folders, in sorted order: whether two runs saw the same pixels, which the
    annotations' hash does not say."""
    digest = hashlib.sha256()
    for path in sorted(p for sub in ("rgb", "depth") for p in (root / sub).glob("*")
                       if p.is_file()):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file: identifies the dataset's annotations a table was scored on."""
    return hashlib.sha256(path.read_bytes()).hexdigest()
