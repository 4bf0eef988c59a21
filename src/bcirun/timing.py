"""One way to time a call, for every latency and fps figure of the project: untimed warm-up
calls, then one timed call per input, with the device synchronised around each timed call so
that asynchronous GPU work is counted. The median and the 90th percentile are reported with
the number of runs and the torch threads, so figures from different scripts compare. Calls
compared with each other (one model against another) are timed side by side, in turn, so that
they share the machine's load (:func:`time_side_by_side`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


@dataclass(frozen=True)
class Timing:
    """Wall-clock times of timed calls, in milliseconds.

    Attributes
    ----------
    times_ms : tuple of float
        One entry per timed call, in call order.
    warmup : int
        Untimed calls made before them.
    threads : int
        ``torch.get_num_threads()`` during the calls (0 when torch was not loaded).
    """

    times_ms: tuple[float, ...]
    warmup: int
    threads: int

    @property
    def runs(self) -> int:
        return len(self.times_ms)

    @property
    def median_ms(self) -> float:
        return float(np.median(self.times_ms))

    @property
    def p90_ms(self) -> float:
        return float(np.percentile(self.times_ms, 90))

    @property
    def fps(self) -> float:
        """Calls per second at the median time."""
        return 1000.0 / self.median_ms

    def row(self, digits: int = 1) -> dict[str, float | int]:
        """``median_ms``, ``p90_ms``, ``runs``, ``warmup`` and ``threads`` for a result row."""
        return {"median_ms": round(self.median_ms, digits), "p90_ms": round(self.p90_ms, digits),
                "runs": self.runs, "warmup": self.warmup, "threads": self.threads}


def _synchronise(device: Any) -> None:
    if device is not None and str(device).startswith("cuda"):
        import torch

        torch.cuda.synchronize(device)


def _threads() -> int:
    import sys

    torch = sys.modules.get("torch")
    return int(torch.get_num_threads()) if torch is not None else 0


def time_calls(call: Callable[[T], Any], inputs: Sequence[T], *, warmup: int = 1,
               device: Any = None) -> Timing:
    """Time ``call(x)`` once for each ``x`` in ``inputs``, after ``warmup`` untimed calls on
    the first inputs (cycled when there are fewer inputs than warm-up calls).

    Parameters
    ----------
    call : callable
        The function timed; its result is discarded.
    inputs : sequence
        One timed call each; repeat an input (``[x] * runs``) to time the same one.
    warmup : int
        Untimed calls before the timed ones (caches, allocators, lazy initialisation).
    device : str or torch.device, optional
        A CUDA device is synchronised before and after each timed call.

    Returns
    -------
    Timing
        The times in milliseconds, the warm-up count and the torch threads.
    """
    return time_side_by_side({"call": call}, inputs, warmup=warmup, device=device)["call"]


def time_side_by_side(calls: Mapping[str, Callable[[T], Any]], inputs: Sequence[T], *,
                      warmup: int = 1, device: Any = None) -> dict[str, Timing]:
    """Time several calls against each other: every call's warm-up first, then for each ``x``
    in ``inputs`` one timed ``call(x)`` of every call in turn, so that a change of the
    machine's load during the run falls on all of them alike and their ratio holds.

    Parameters
    ----------
    calls : mapping of str to callable
        The functions timed, by name; their results are discarded.
    inputs, warmup, device
        As in :func:`time_calls`, for each call.

    Returns
    -------
    dict of str to Timing
        One :class:`Timing` per name of ``calls``.
    """
    if not calls:
        raise ValueError("time_side_by_side needs at least one call to time")
    if not inputs:
        raise ValueError("timing needs at least one input to time")
    if warmup < 0:
        raise ValueError(f"warmup must be >= 0, got {warmup}")
    for call in calls.values():
        for k in range(warmup):
            call(inputs[k % len(inputs)])
    times: dict[str, list[float]] = {name: [] for name in calls}
    for x in inputs:
        for name, call in calls.items():
            _synchronise(device)
            start = time.perf_counter()
            call(x)
            _synchronise(device)
            times[name].append(1000.0 * (time.perf_counter() - start))
    return {name: Timing(tuple(t), warmup, _threads()) for name, t in times.items()}
