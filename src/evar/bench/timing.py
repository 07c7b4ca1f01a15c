"""Small timing helpers shared by the benchmarks."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_seconds(fn: Callable[[], object], *, min_repeats: int = 3, min_total_s: float = 0.5,
                   max_repeats: int = 1000) -> float:
    """Median wall time of ``fn()`` after one warm-up call.

    Repeats at least ``min_repeats`` times and until ``min_total_s`` seconds have been spent
    (at most ``max_repeats`` times).
    """
    fn()
    times: list[float] = []
    spent = 0.0
    while len(times) < max_repeats and (len(times) < min_repeats or spent < min_total_s):
        start = time.perf_counter()
        fn()
        elapsed = time.perf_counter() - start
        times.append(elapsed)
        spent += elapsed
    return statistics.median(times)
