"""What a simulated run shows: one of three verdicts (notes in :mod:`traffic.simulate`)."""

from __future__ import annotations

import enum
from typing import Iterable

__all__ = ["Verdict", "overall"]


class Verdict(enum.Enum):
    """What a simulated run (or a set of runs) shows; ``verdict.message`` explains it."""

    CONVERGED = "converged: within the convergence tolerance by the end of the horizon, without collision"
    DIVERGING = ("diverging: a collision, or a run that misses the tolerance and whose sampled state norm "
                 "still grows at its end (growth rate > 0) or ends above where it started")
    INCONCLUSIVE = ("inconclusive: neither converged nor diverging within the horizon (decaying too slowly "
                    "to meet the tolerance, or stopped early because another run failed)")

    @property
    def message(self) -> str:
        return self.value

    @property
    def label(self) -> str:
        """The verdict in one word."""
        return self.name.lower()


def overall(verdicts: Iterable[Verdict]) -> Verdict:
    """Diverging if one run diverges, converged if every run converges, else inconclusive."""
    verdicts = list(verdicts)
    if any(v is Verdict.DIVERGING for v in verdicts):
        return Verdict.DIVERGING
    if verdicts and all(v is Verdict.CONVERGED for v in verdicts):
        return Verdict.CONVERGED
    return Verdict.INCONCLUSIVE
