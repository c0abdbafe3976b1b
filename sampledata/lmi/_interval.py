"""The interval check both lifted certificates share: halve until a Taylor bound proves the sign."""

from __future__ import annotations

import math
from typing import Callable


def interval_check(bound: Callable[[float, float], float], lmax_at: Callable[[float], float], start: float,
                   end: float, margin: float, budget: int, floor: float) -> tuple[float, float | None]:
    """Prove ``lambda_max <= -margin`` on ``[start, end]`` from an interval bound.

    `bound(a, b)` bounds ``lambda_max`` on ``[a, b]`` from above; `lmax_at(h)`
    is its value at ``h``. Intervals whose bound is not below ``-margin`` are
    halved; every split costs one unit of `budget`, and an interval float
    arithmetic cannot halve ends the check, so it always stops.

    Returns ``(verified margin, None)`` (at most `floor`), ``(-inf, h)`` with
    a hold where the sign fails, or ``(-inf, None)`` when undecided.
    """
    worst = floor
    stack, splits = [(start, end)], 0
    while stack:
        a, b = stack.pop()
        ub = bound(a, b)
        if ub <= -margin:
            worst = min(worst, -ub)
            continue
        for h in (a, b):
            if lmax_at(h) > -margin:
                return -math.inf, h
        m = (a + b) / 2
        if splits >= budget or not a < m < b:
            return -math.inf, None
        splits += 1
        stack += [(a, m), (m, b)]
    return worst, None
