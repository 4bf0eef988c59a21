"""Where a result came from: the commit of the code that produced it."""

from __future__ import annotations

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]  # the checkout holding src/oognet


def code_version(repo: Path = REPO) -> str:
    """The commit of the checkout ``repo`` (this code's by default; ``git rev-parse HEAD``), with
    ``+uncommitted changes`` when the checkout differs from it, or ``"unknown (...)"`` outside a
    git checkout: ties a table to the code that produced it."""
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain",
                                "--untracked-files=no"], check=True, capture_output=True,
                               text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError) as exc:
        return f"unknown ({repo} is not a git checkout: {exc})"
    return f"{head}+uncommitted changes" if dirty else head
