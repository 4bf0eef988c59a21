"""Algorithm 3 (object selection, 4.2): the detected objects' centroids flash in random
order and the P300 decoder picks the one the user attends to.

The sequence S is ``repetitions`` random permutations of the detected objects, one flash
every ``soa_s`` (the oddball of the training session, 4.5.2). Each flash's window gets the
decoder's target probability; the object whose flashes have the highest mean is chosen if
that mean reaches ``min_probability``; otherwise no P300 was detected and the system returns
to the start (Algorithm 3, lines 28-34). Deciding on the mean over repetitions rather than on
the first flash above threshold is our reading of "for Objects in S ... if P300 detected":
it is what the repetitions of the training protocol are for.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Flash:
    """One flash: onset (s from the sequence's start) and the detection's index."""

    onset_s: float
    index: int


def flash_sequence(n_objects: int, repetitions: int, soa_s: float,
                   rng: np.random.Generator) -> list[Flash]:
    """Sequence S: ``repetitions`` random permutations of the ``n_objects`` detections."""
    if n_objects < 1 or repetitions < 1 or soa_s <= 0:
        raise ValueError(f"need n_objects >= 1, repetitions >= 1 and soa_s > 0, got "
                         f"{n_objects}, {repetitions}, {soa_s}")
    order = np.concatenate([rng.permutation(n_objects) for _ in range(repetitions)])
    return [Flash(k * soa_s, int(i)) for k, i in enumerate(order)]


@dataclass(frozen=True)
class Choice:
    """The outcome of one selection: the chosen detection (``None``: no P300) and the mean
    target probability of every detection."""

    index: int | None
    scores: tuple[float, ...]


def choose(flashes: Sequence[Flash], target_probabilities: Sequence[float], n_objects: int,
           min_probability: float = 0.5) -> Choice:
    """Algorithm 3's decision from each flash's P300 probability."""
    if len(flashes) != len(target_probabilities):
        raise ValueError(f"{len(flashes)} flashes but {len(target_probabilities)} probabilities")
    sums, counts = np.zeros(n_objects), np.zeros(n_objects)
    for flash, p in zip(flashes, target_probabilities, strict=True):
        if not 0 <= flash.index < n_objects:
            raise ValueError(f"flash of detection {flash.index}, but there are {n_objects}")
        sums[flash.index] += p
        counts[flash.index] += 1
    scores = np.divide(sums, counts, out=np.zeros(n_objects), where=counts > 0)
    best = int(np.argmax(scores))
    return Choice(best if scores[best] >= min_probability else None,
                  tuple(float(s) for s in scores))
