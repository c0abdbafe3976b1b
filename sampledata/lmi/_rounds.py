"""The one certify loop: propose by an SDP on a grid of holds, check on the whole interval, refine, repeat.

Every certificate, synthesis and safe set of the package runs it
(:mod:`sampledata.options` says what its options mean); only what is
proposed, how it is checked and how the grid is refined differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Generic, Iterable, TypeVar

import numpy as np

__all__ = ["Stop", "refine_rounds", "add_failing_hold", "finer_grid", "doubled_grid"]

R = TypeVar("R")


@dataclass(frozen=True)
class Stop(Generic[R]):
    """What a proposal returns instead of matrices when there is nothing to check: the loop ends with `result`."""

    result: R


def refine_rounds(propose: Callable[[list[float]], Any], check: Callable[[Any, list[float]], tuple[R, Any]],
                  holds: Iterable[Any], rounds: int,
                  refine: Callable[[list[float], Any], list[float] | None],
                  done: Callable[[R], bool] = lambda result: bool(getattr(result, "certified", False))) -> R:
    """Propose, check, refine: `rounds` proposals at most.

    Parameters
    ----------
    propose : callable
        ``propose(holds)``: a proposal for `check`, or a :class:`Stop`
        (an infeasible or failed SDP) whose result ends the loop.
    check : callable
        ``check(proposal, holds) -> (result, bad)``: the proposal checked on the
        whole interval; `bad` is where it failed (None: undecided or unknown).
    holds : sequence
        The first grid (holds, or points of a box).
    rounds : int
        Proposals at most, >= 1 (validated by the caller).
    refine : callable
        ``refine(holds, bad)``: the next grid, or None to stop.
    done : callable, optional
        Whether a result ends the loop (default: its ``certified``).

    Returns
    -------
    result
        The first done result, else the last one checked.
    """
    hs: list[Any] | None = list(holds)
    result: R | None = None
    for _ in range(rounds):
        assert hs is not None
        proposal = propose(hs)
        if isinstance(proposal, Stop):
            return proposal.result
        result, bad = check(proposal, hs)
        if done(result):
            break
        hs = refine(hs, bad)
        if hs is None:
            break
    return result  # type: ignore[return-value]  # rounds >= 1: a result or a Stop


def add_failing_hold(holds: list[Any], bad: Any) -> list[Any] | None:
    """The grid with the failing hold added; None when there is none or it is already there (no progress)."""
    if bad is None or bad in holds:
        return None
    return sorted(holds + [bad])


def finer_grid(holds: list[float], bad: Any) -> list[float]:
    """The same interval with every midpoint added (``2 n - 1`` holds)."""
    return [float(h) for h in np.linspace(holds[0], holds[-1], 2 * len(holds) - 1)]


def doubled_grid(holds: list[float], bad: Any) -> list[float]:
    """The same interval with twice as many equally spaced holds (``2 n``)."""
    return [float(h) for h in np.linspace(holds[0], holds[-1], 2 * len(holds))]
