"""Argument checks shared by the feature extractors and classifiers."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from eegnets.projections import _check_epochs

__all__ = ["check_choice", "check_epochs", "check_positive"]

check_epochs = _check_epochs


def check_choice(name: str, value: object, allowed: Sequence[object]) -> None:
    """Raise ``ValueError`` naming ``name`` and the allowed values unless ``value`` is one."""
    if value not in allowed:
        listed = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"{name} must be one of {listed}, got {value!r}")


def check_positive(name: str, value: float, integer: bool = False) -> None:
    """Raise ``ValueError`` unless ``value`` is a positive number (an int if ``integer``)."""
    if integer and (not isinstance(value, int | np.integer) or value <= 0):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if not value > 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
