"""How a certificate is searched and checked: one options object, with every default in this module.

Every certificate and search of :mod:`sampledata.lmi` (and the safe sets)
runs the same loop (:func:`sampledata.lmi._rounds.refine_rounds`): an SDP on
a grid of `grid_size` holds proposes the matrices, a numpy check that may
split the interval `budget` times verifies them on the whole interval with
the verified `margin`, and the grid is refined before the next SDP, `rounds`
SDPs at most. `rounds` always counts SDPs; how the grid is refined between
them (the failing hold added, or the grid made finer) is the function's own
and written in its docstring.

The defaults differ where a family of problems needs it, each for a reason
written beside it; the functions' keyword defaults are read from here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .validation import as_count, as_positive

__all__ = ["CertifyOptions", "DEFAULT_MARGIN", "DEFAULTS", "STAGGERED_DEFAULTS", "GUARANTEED_DEFAULTS",
           "SYNTHESIS_DEFAULTS", "SAFE_SET_DEFAULTS"]

#: Default verified margin of every certificate (its matrices scaled as each form says).
DEFAULT_MARGIN = 1e-9


@dataclass(frozen=True)
class CertifyOptions:
    """The options of a certificate's search and check, validated.

    Attributes
    ----------
    grid_size : int
        Holds of the first SDP, equally spaced on the interval, >= 2.
    rounds : int
        SDPs solved at most, >= 1.
    budget : int
        Interval splits (each at most one matrix exponential) a check may
        spend per candidate, >= 2; an undecided check is not a certificate.
    solver : str or None
        Who proposes the matrices (None or "auto": the package's choice);
        the numpy check decides either way.
    margin : float
        Verified margin, > 0.
    time_limit : float or None
        Seconds a search may take (None: no limit), > 0.

    Examples
    --------
    >>> import sampledata as sd
    >>> sd.CertifyOptions(budget=8000).replace(rounds=4).rounds
    4
    """

    grid_size: int = 10
    rounds: int = 8
    budget: int = 4000
    solver: str | None = None
    margin: float = DEFAULT_MARGIN
    time_limit: float | None = None

    def __post_init__(self) -> None:
        for name, least in (("grid_size", 2), ("rounds", 1), ("budget", 2)):
            object.__setattr__(self, name, as_count(getattr(self, name), name, least))
        object.__setattr__(self, "margin", as_positive(self.margin, "margin"))
        if self.time_limit is not None:
            object.__setattr__(self, "time_limit", as_positive(self.time_limit, "time_limit"))

    def replace(self, **changes) -> "CertifyOptions":
        """A copy with some options changed, validated again.

        Parameters
        ----------
        **changes
            Options by name.

        Returns
        -------
        CertifyOptions
        """
        return dataclasses.replace(self, **changes)


#: The lifted certificates and their searches (static feedback, delays, digital loops, robust).
DEFAULTS = CertifyOptions()
#: The staggered certificate has one block per phase at every hold: its first SDP starts from fewer holds.
STAGGERED_DEFAULTS = CertifyOptions(grid_size=6)
#: The guaranteed cost's SDP carries the cost's blocks too: four SDPs, each adding the failing hold.
GUARANTEED_DEFAULTS = CertifyOptions(rounds=4)
#: Syntheses re-solve a larger SDP on a finer grid each round: three rounds.
SYNTHESIS_DEFAULTS = CertifyOptions(rounds=3)
#: Safe sets: three SDPs per decay rate, each on a grid twice as fine.
SAFE_SET_DEFAULTS = CertifyOptions(rounds=3)
