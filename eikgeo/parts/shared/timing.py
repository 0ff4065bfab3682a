"""Timing a call the way the report's comparisons do: the fastest of a few repeats."""

import math
import time


def best_time(fn, repeats):
    """``(result, fastest wall time in seconds)`` of ``repeats`` calls of ``fn()`` (at least
    one): the fastest, as the least disturbed by other work on the machine."""
    best, out = math.inf, None
    for _ in range(max(1, repeats)):
        clock = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - clock)
    return out, best
