"""Design when the holds are random: the gain of least expected cost, certified by its enclosures.

:func:`random_hold_state_feedback` minimises the expected cost over independent
holds of a known law (one LMI on the law's quadrature points,
:func:`~sampledata.lmi.lifted_synthesis.expected_cost_design`); only the proved
enclosures of its mean-square radius and expected cost on the whole law
(:mod:`sampledata.timing`) certify it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cost import timing_last
from .errors import InvalidValueError
from .laws import Continuous
from .lmi.lifted_synthesis import expected_cost_design
from .lmi.recheck import closed_by
from .results import AnswerKind, Result, SolverStats, Status, Verifiable
from .specs import Holds, as_holds
from .system import SampledDataSystem
from .timing import expected_cost, hold_distribution, mean_square_radius
from .validation import as_count
from ._blas import one_blas_thread

__all__ = ["RandomHoldSynthesis", "random_hold_state_feedback"]


@dataclass(frozen=True, repr=False)
class RandomHoldSynthesis(Result, Verifiable):
    """A gain of least expected cost under independent random holds (:func:`random_hold_state_feedback`).

    Attributes
    ----------
    K : ndarray, shape (ninputs, nstates), or None
        Gain of ``u = -K x(t_k)``; None when the synthesis failed.
    expected_cost : ExpectedCost or float
        Its expected cost under the holds, with its proved enclosure
        (:func:`~sampledata.expected_cost`); inf when it is not mean-square stable.
    radius : MeanSquareRadius or float
        Its mean-square spectral radius with its proved enclosure
        (:func:`~sampledata.mean_square_radius`).
    value : float
        The SDP's optimum ``trace(Z_c)``, the expected cost on the design's own
        quadrature points (a solver claim only).
    holds, weights : tuple of float
        The design's quadrature points (s) and probabilities.
    status : Status
        ``CERTIFIED`` only when the enclosures prove the gain mean-square stable
        (the radius's upper end below 1) with a bounded expected cost; the SDP on
        the quadrature points proves nothing by itself. ``NOT_VERIFIED`` otherwise.
    stats : SolverStats or None
    law : Holds or None
        The hold law the enclosures are of.
    Q, R, X0 : ndarray or None
        The cost's weights and initial covariance (None: the identity).
    """

    K: NDArray[np.float64] | None
    expected_cost: float
    radius: float
    value: float
    holds: tuple[float, ...]
    weights: tuple[float, ...]
    status: Status
    stats: SolverStats | None = field(default=None, compare=False)
    law: Any = field(default=None, compare=False)
    Q: Any = field(default=None, compare=False)
    R: Any = field(default=None, compare=False)
    X0: Any = field(default=None, compare=False)

    @property
    def certified(self) -> bool:
        return self.status.certified

    def recheck(self, loop: Any, *, margin: float, budget: int) -> RandomHoldSynthesis:
        """The design checked again: its radius and expected cost enclosed afresh for the loop its gain closes.

        Parameters
        ----------
        loop : control.StateSpace or SampledDataSystem
            The plant (or the loop it closes with `K`).
        margin, budget
            Not used: the enclosures have their own accuracy (:func:`~sampledata.mean_square_radius`).

        Returns
        -------
        RandomHoldSynthesis
            With the fresh enclosures; certified only if they prove it and the
            stored upper ends are not below them.
        """
        if self.K is None:
            return dataclasses.replace(self, status=Status.NOT_VERIFIED) if self.certified else self
        if self.law is None or self.Q is None or self.R is None:
            raise InvalidValueError("this RandomHoldSynthesis has no hold law or weights: there is nothing to check "
                                    "it by")
        sys = closed_by(loop, self.K)
        radius = mean_square_radius(sys, self.law)
        cost = expected_cost(sys, self.Q, self.R, self.law, self.X0)
        slack = 1 + 1e-12
        claimed = (getattr(self.radius, "upper", math.nan), getattr(self.expected_cost, "upper", math.nan))
        kept = (radius.stable and math.isfinite(cost.upper) and claimed[0] * slack >= radius.upper
                and claimed[1] * slack >= cost.upper)
        return dataclasses.replace(self, expected_cost=cost, radius=radius,
                                   status=Status.CERTIFIED if kept else Status.NOT_VERIFIED)

    @property
    def kind(self) -> AnswerKind:
        """``BOUNDED`` when certified (the proof is the radius's and the cost's enclosures), else ``NONE``."""
        return AnswerKind.BOUNDED if self.certified else AnswerKind.NONE

    def summary(self) -> str:
        """The design, its expected cost and mean-square radius, in a few lines.

        Returns
        -------
        str
        """
        head = f"RandomHoldSynthesis over {len(self.holds)} hold points in [{min(self.holds):g}, {max(self.holds):g}]"
        if self.K is None:
            return f"{head}: no gain\n  status: {self.status.message}"
        upper = getattr(self.radius, "upper", math.nan)
        cost_upper = getattr(self.expected_cost, "upper", math.nan)
        if self.certified:
            claim = (f"  claim: mean-square stable, proved (radius <= {upper:.6g}); expected cost <= {cost_upper:.6g}, "
                     "E int x'Qx + u'Ru dt over independent holds, intersample included")
        else:
            claim = f"  status: {self.status.message} (the radius's enclosure reaches {upper:.6g})"
        cost, radius = float(self.expected_cost), float(self.radius)
        return f"{head}: expected cost {cost:.6g} (mean-square radius {radius:.4f})\n" + claim


def _design_points(holds: Any, points: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The design's quadrature: mid-quantiles of equal probability for a continuous law, else its atoms."""
    spec = as_holds(holds, modes=False)
    assert isinstance(spec, Holds)
    law = spec.law()
    if isinstance(law, Continuous):
        h = np.array([law.ppf(q) for q in (np.arange(points) + 0.5) / points])
        if not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise InvalidValueError("holds must be a distribution of finite holds > 0")
        return h, np.full(points, 1.0 / points)
    return hold_distribution(spec)


@one_blas_thread
def random_hold_state_feedback(
    plant: control.StateSpace,
    Q: ArrayLike,
    R: ArrayLike,
    holds: Any,
    X0: ArrayLike | None = None,
    *,
    points: int = 8,
    solver: str | None = None,
) -> RandomHoldSynthesis:
    """State feedback of least expected cost when the holds are independent draws of a distribution.

    The gain minimises the expected cost on the design's quadrature points of
    the holds (one LMI: :func:`~sampledata.lmi.lifted_synthesis.expected_cost_design`);
    its mean-square radius and expected cost are then enclosed on the whole law
    (:func:`~sampledata.mean_square_radius`, :func:`~sampledata.expected_cost`),
    and only those enclosures certify it. The arguments are in :func:`lqrd`'s
    order, ``(plant, Q, R, holds)``; ``(plant, holds, Q, R)`` of 0.2 still
    works for one release with a :class:`DeprecationWarning`.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant.
    Q, R : array_like
        The continuous cost, as in :func:`~sampledata.lqrd`.
    holds : Holds or scipy.stats distribution
        The hold law (:class:`~sampledata.Holds`).
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (identity by default).
    points : int, optional
        Quadrature points of the design for a continuous law (mid-quantiles of
        equal probability); a discrete one is used exactly. The SDP has one
        block of ``nstates (points + 1) + nstates + ninputs`` rows.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional

    Returns
    -------
    RandomHoldSynthesis
    """
    Q, R, holds = timing_last("random_hold_state_feedback", Q, R, holds)
    as_count(points, "points", 1)
    hs, ws = _design_points(holds, points)
    K, value, failure, stats = expected_cost_design(plant, hs, ws, Q, R, X0=X0, solver=solver)
    points_ = (tuple(float(h) for h in hs), tuple(float(x) for x in ws))
    asked = dict(law=holds, Q=Q, R=R, X0=X0)
    if K is None:
        return RandomHoldSynthesis(None, math.inf, math.nan, math.nan, *points_, failure or Status.SOLVER_FAILED,
                                   stats, **asked)
    sys = SampledDataSystem(plant, K)
    radius = mean_square_radius(sys, holds)
    cost = expected_cost(sys, Q, R, holds, X0=X0)
    proved = radius.stable and math.isfinite(cost.upper)
    return RandomHoldSynthesis(K, cost, radius, value, *points_, Status.CERTIFIED if proved else Status.NOT_VERIFIED,
                               stats, **asked)
