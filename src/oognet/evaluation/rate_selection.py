"""A learning rate kept on validation images: of one network trained at several rates, the
one of the best validation score, and the record and sentence that say how it was chosen."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from torch import nn

from oognet.data.dataset import GraspDataset, Sample
from oognet.evaluation.checkpoint_cache import Trained
from oognet.evaluation.inference import held_out_samples

# Validation scores a learning rate is chosen by: record field -> what it holds.
VALIDATION_METRICS = {"val_box_ap50": "box AP50", "val_mapg": "mAPg"}


def pct(x: float) -> float:
    """A fraction in [0, 1] as % rounded to 0.1; NaN stays NaN."""
    return round(100 * x, 1) if math.isfinite(x) else float("nan")


def select_rate(name: str, candidates: dict[float, Trained], val_set: GraspDataset,
                key: str, score: Callable[[nn.Module, Sequence[Sample]], float]
                ) -> tuple[Trained, dict[str, Any]]:
    """Of models ``name`` trained at several learning rates, the one of the best ``score``
    (in [0, 1]; ``key`` of :data:`VALIDATION_METRICS` names it) on the validation images (the
    first on ties), and the record of the choice: ``{"lr", key: {rate: %}}``, ``key: None``
    for a single candidate, which is taken as is."""
    if len(candidates) == 1:
        lr, only = next(iter(candidates.items()))
        return only, {"lr": lr, key: None}
    samples = held_out_samples(val_set)  # read once for all candidates
    scores = {lr: score(t.model, samples) for lr, t in candidates.items()}
    best = max(scores, key=lambda lr: scores[lr])
    listed = ", ".join(f"lr {lr:g}: {pct(v):.1f} %" for lr, v in scores.items())
    print(f"{name}, validation {VALIDATION_METRICS[key]} ({len(val_set)} images): {listed}; "
          f"keeping lr {best:g}")
    return candidates[best], {"lr": best, key: {f"{lr:g}": pct(v) for lr, v in scores.items()}}


def rate_note(name: str, selection: dict[str, Any] | None) -> str:
    """A sentence for the table's footnote on how model ``name``'s learning rate was set
    (``selection`` as :func:`select_rate` records it); empty for ``None``."""
    if selection is None:
        return ""
    key = next(k for k in VALIDATION_METRICS if k in selection)
    if selection[key] is None:
        return f" {name} learning rate {selection['lr']:g}."
    tried = ", ".join(f"{lr} ({v:.1f} %)" for lr, v in selection[key].items())
    return (f" {name} learning rate {selection['lr']:g}, the best validation "
            f"{VALIDATION_METRICS[key]} of {tried}.")
