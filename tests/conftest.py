"""Fixtures shared by the packages' tests, and markers by directory: each test under
``tests/<package>/`` is marked with that package's name (``-m oognet``), each test directly
under ``tests/`` with ``project`` (configs, ``train.py``, the import rule)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from omegaconf import DictConfig

from bcirun.config import compose_run_config

TESTS = Path(__file__).resolve().parent
PACKAGE_MARKERS = ("bcirun", "eegnets", "oognet", "system")


def directory_marker(path: Path) -> str:
    """The marker of a test file at ``path``: its package folder's name, else ``project``."""
    parts = path.resolve().relative_to(TESTS).parts
    return parts[0] if len(parts) > 1 and parts[0] in PACKAGE_MARKERS else "project"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        item.add_marker(directory_marker(Path(item.fspath)))


@pytest.fixture
def compose_train(tmp_path) -> Callable[[list[str]], DictConfig]:
    """Compose ``configs/train.yaml`` with overrides as a run in ``tmp_path`` would see it."""
    return lambda overrides: compose_run_config(overrides, tmp_path)
