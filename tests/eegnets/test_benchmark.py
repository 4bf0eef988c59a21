"""The decoder benchmark times consecutive batches through bcirun.timing, after one
untimed warm-up batch, and drops a trailing incomplete batch."""

from __future__ import annotations

import numpy as np

from eegnets.benchmark import batch_latency


class CountingDecoder:
    """Stands in for an EEGDecoder: records the batch size of each call."""

    def __init__(self) -> None:
        self.sizes: list[int] = []

    def predict_proba(self, x) -> np.ndarray:
        self.sizes.append(len(x))
        return np.zeros((len(x), 2))


def test_batches_are_timed_once_each_after_a_warmup():
    decoder = CountingDecoder()
    timing = batch_latency(decoder, np.zeros((10, 3, 8)), batch=4)
    assert decoder.sizes == [4, 4, 4]          # warm-up on the first batch, then two batches
    assert timing.runs == 2 and timing.warmup == 1
    assert all(t >= 0 for t in timing.times_ms)


def test_single_trials_are_timed_one_call_each():
    decoder = CountingDecoder()
    assert batch_latency(decoder, np.zeros((5, 3, 8)), batch=1).runs == 5
    assert decoder.sizes == [1] * 6
