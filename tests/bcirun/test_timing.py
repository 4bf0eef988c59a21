"""bcirun.timing: warm-up calls are untimed, each input is timed once, and the statistics are
those of the recorded times."""

from __future__ import annotations

import time

import pytest

from bcirun.timing import Timing, time_calls, time_side_by_side


def test_warmup_calls_come_first_and_are_not_timed() -> None:
    seen: list[int] = []
    timing = time_calls(seen.append, [1, 2, 3], warmup=5)
    assert seen == [1, 2, 3, 1, 2, 1, 2, 3]  # warm-up cycles the inputs, then one call each
    assert timing.runs == 3 and timing.warmup == 5


def test_the_times_measure_the_call() -> None:
    """A call that sleeps 20 ms is timed at no less than 20 ms (sleep never returns early)."""
    timing = time_calls(lambda s: time.sleep(s), [0.02] * 3, warmup=0)
    assert all(t >= 20.0 for t in timing.times_ms)
    assert timing.median_ms >= 20.0 and timing.fps <= 50.0


def test_statistics_of_known_times() -> None:
    timing = Timing(times_ms=tuple(float(t) for t in range(1, 11)), warmup=2, threads=1)
    assert timing.median_ms == 5.5
    assert timing.p90_ms == pytest.approx(9.1)
    assert timing.fps == pytest.approx(1000 / 5.5)
    assert timing.row() == {"median_ms": 5.5, "p90_ms": 9.1, "runs": 10, "warmup": 2,
                            "threads": 1}


def test_torch_threads_are_recorded() -> None:
    torch = pytest.importorskip("torch")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        assert time_calls(lambda x: x, [0]).threads == 1
    finally:
        torch.set_num_threads(threads)


@pytest.mark.parametrize(("inputs", "warmup", "message"),
                         [([], 1, "at least one input"), ([1], -1, "warmup must be >= 0")])
def test_bad_arguments_are_refused(inputs: list[int], warmup: int, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        time_calls(lambda x: x, inputs, warmup=warmup)


def test_side_by_side_timing_takes_turns_after_every_warm_up():
    seen: list[str] = []
    timings = time_side_by_side({"a": lambda x: seen.append(f"a{x}"),
                                 "b": lambda x: seen.append(f"b{x}")}, [1, 2], warmup=1)
    assert seen == ["a1", "b1", "a1", "b1", "a2", "b2"]
    assert {k: (t.runs, t.warmup) for k, t in timings.items()} == {"a": (2, 1), "b": (2, 1)}
    with pytest.raises(ValueError, match="at least one call"):
        time_side_by_side({}, [1])
