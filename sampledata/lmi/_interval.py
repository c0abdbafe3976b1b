"""What both lifted certificates share: the interval check and the cutting-plane rounds around it."""

from __future__ import annotations

import math
from typing import Callable

from ..results import Certificate, Status

#: ``math.exp`` overflows above about 709: a Taylor bound needing more is infinite.
EXP_MAX = 700.0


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


def cutting_planes(sdp: Callable, check: Callable, hs: list[float], rounds: int, margin: float,
                   certificate: Callable[..., Certificate]) -> Certificate:
    """Propose ``P`` by an SDP on the holds `hs`, check it on the whole interval, add the failing hold, repeat.

    `sdp(hs)` returns ``(failure, stats, t_opt, P)``; `check(P)` returns
    ``(margin, failing hold or None, P scaled)`` (see :func:`interval_check`);
    `certificate(status, margin, matrices, stats, hs)` builds the result. At
    most `rounds` SDPs; an undecided check ends the rounds as ``BUDGET_SPENT``.
    """
    cert = certificate(Status.NOT_VERIFIED, math.nan, {}, None, hs)
    for _ in range(rounds):
        failure, stats, t_opt, P = sdp(hs)
        if failure is not None:
            return certificate(failure, t_opt, {}, stats, hs)
        got, bad, P = check(P)
        status = Status.CERTIFIED if got >= margin else (Status.BUDGET_SPENT if bad is None else Status.NOT_VERIFIED)
        cert = certificate(status, got, {"P": P}, stats, hs)
        if cert.certified or bad is None or bad in hs:
            break
        hs = sorted(hs + [bad])
    return cert

