"""Several loops at once: one lifted certificate common to every loop of a set (say, populations of drivers).

For loops ``x_(k+1) = Phi_j(h) x_k`` of the same size (the same plant with
different parameters, or the same gain on different plants), one ``P > 0``
with the lifted decrease ``F_j(h) < -eps I`` of :mod:`sampledata.lmi.lifted`
for every loop ``j`` and every hold ``h`` in ``[0, delta]`` makes ``x^T P x``
a common Lyapunov function: each loop is stable for every sampling pattern
with holds at most ``delta``, and so is any switching among the loops at the
samples. The SDP holds every loop's blocks on one grid of holds (the
structured solver of :mod:`sampledata.lmi.dense` takes them all), the
interval check runs once per loop, and a failing hold of any loop joins the
grid. Every loop is normalised with the first loop's coordinates and time
unit, so that one ``P`` serves all.

The claim covers the loops given, not what lies between them: the lifted
maps are not affine in a driver's parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..options import DEFAULTS, CertifyOptions
from ..errors import DimensionError, InvalidValueError
from ..exact import continuous_abscissa, periodic_hold_limit
from ..results import Certificate, CertifiedHoldLimit, Form, Status
from ..scaling import Normalisation, normalise, rescaled
from ..search import descending_search
from ..system import SampledDataSystem
from ..validation import as_matrix, as_positive
from ._interval import Verifier, _status, cutting_planes
from ._static import StaticFamily
from .lifted import DESCENT_PROBES
from .solve import choose_solver, solve_congruences
from .._blas import one_blas_thread

__all__ = ["LoopSet", "RobustCertificate", "robust_certificate", "robust_hold_limit"]


@dataclass(frozen=True, eq=False)
class LoopSet:
    """Static-gain loops of one size, certified together by one quadratic Lyapunov function.

    Parameters
    ----------
    systems : sequence of SampledDataSystem
        At least one; all with the same number of states.
    """

    systems: tuple[SampledDataSystem, ...]

    def __post_init__(self) -> None:
        systems = tuple(self.systems) if isinstance(self.systems, Sequence) else ()
        if not systems:
            raise InvalidValueError("systems must be a non-empty sequence of sampledata.SampledDataSystem")
        for i, s in enumerate(systems):
            if not isinstance(s, SampledDataSystem):
                raise InvalidValueError(f"systems[{i}] must be a sampledata.SampledDataSystem; got {type(s).__name__}")
            if s.nstates != systems[0].nstates:
                raise DimensionError(f"systems[{i}] has {s.nstates} states; systems[0] has {systems[0].nstates}")
        object.__setattr__(self, "systems", systems)

    @property
    def nstates(self) -> int:
        """States of every loop."""
        return self.systems[0].nstates

    def __len__(self) -> int:
        return len(self.systems)

    def continuous_abscissa(self) -> float:
        """The largest continuous-loop abscissa of the set: negative when every ``A + A1`` is Hurwitz.

        Returns
        -------
        float
        """
        return max(continuous_abscissa(s) for s in self.systems)


@dataclass(frozen=True, repr=False)
class RobustCertificate(Certificate):
    """A lifted certificate common to a set of loops; its claim names how many.

    Attributes
    ----------
    loops : int
        The loops of the set it was computed for.
    """

    loops: int = 0

    def claim_fields(self) -> dict[str, str]:
        """The claim's numbers, with the number of loops (``loops``).

        Returns
        -------
        dict of str to str
        """
        return {**super().claim_fields(), "loops": str(self.loops)}


def _loops(loops: LoopSet | Sequence[SampledDataSystem] | SampledDataSystem) -> LoopSet:
    if isinstance(loops, LoopSet):
        return loops
    if isinstance(loops, SampledDataSystem):
        return LoopSet((loops,))
    if isinstance(loops, (str, bytes)) or not isinstance(loops, Sequence):
        raise InvalidValueError(f"loops must be a LoopSet or a sequence of sampledata.SampledDataSystem; got "
                                f"{type(loops).__name__}")
    return LoopSet(tuple(loops))


def robust_normalisation(loops: LoopSet) -> Normalisation:
    """Every loop in the first loop's normalised coordinates and time unit (exact).

    Parameters
    ----------
    loops : LoopSet

    Returns
    -------
    Normalisation
        Its ``system`` is the :class:`LoopSet` of the rescaled loops.
    """
    first = normalise(loops.systems[0])
    scaled = LoopSet((first.system,) + tuple(rescaled(s, first.d, first.c) for s in loops.systems[1:]))
    return Normalisation(scaled, first.d, first.c)  # type: ignore[type-var]


def _check(families, P, budget: int, end: float, margin: float):
    """The interval check of every loop: ``(least margin, failing hold or None, P scaled)``."""
    worst, scaled = math.inf, P
    for family in families:
        verifier = Verifier(family, (P + P.T) / 2, budget)
        got, bad = verifier.run(0.0, end, margin)
        scaled = verifier.P
        if got < margin:
            return got, bad, scaled
        worst = min(worst, got)
    return worst, None, scaled


@one_blas_thread
def robust_certificate(
    loops: LoopSet | Sequence[SampledDataSystem],
    delta: float,
    *,
    grid_size: int = DEFAULTS.grid_size,
    solver: str | None = DEFAULTS.solver,
    margin: float = DEFAULTS.margin,
    rounds: int = DEFAULTS.rounds,
    budget: int = DEFAULTS.budget,
    candidates: Sequence[ArrayLike] = (),
) -> Certificate:
    """Certificate that every loop of a set is stable for every sampling pattern with holds in ``(0, delta]``.

    Parameters
    ----------
    loops : LoopSet or sequence of SampledDataSystem
        Static gains without reaction delay, all of one size.
    delta : float
        Longest hold, > 0.
    grid_size, solver, margin, rounds, budget
        As in :func:`sampledata.lifted_certificate` (the solver proposes, the
        interval check of every loop decides).
    candidates : sequence of array_like, shape (nstates, nstates), optional
        Matrices ``P`` checked before any SDP.

    Returns
    -------
    RobustCertificate
        ``Form.LIFTED_ROBUST`` with the common ``P``.
    """
    loops = _loops(loops)
    delta = as_positive(delta, "delta")
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver, margin=margin)
    n = loops.nstates
    Ps = [as_matrix(P, f"candidates[{i}]", rows=n, cols=n, context="(nstates, nstates)")
          for i, P in enumerate(candidates)]
    if loops.continuous_abscissa() >= 0:
        return RobustCertificate(Status.UNSTABLE_LOOP, delta, form=Form.LIFTED_ROBUST, loops=len(loops))
    norm = robust_normalisation(loops)
    families = [StaticFamily.of(s).cached() for s in norm.system.systems]
    end = norm.time(delta)
    name = choose_solver(options.solver, n, dense=True)

    def certificate(status, got, mats, stats, hs):
        return RobustCertificate(status, end, got, mats, stats, form=Form.LIFTED_ROBUST, grid=hs, loops=len(loops))

    def check(P):
        return _check(families, P, options.budget, end, options.margin)

    def sdp(hs):
        return solve_congruences([f.terms(h) for f in families for h in hs], n, name)

    hs = [float(h) for h in np.linspace(0.0, end, options.grid_size)]
    return norm.restore(cutting_planes(sdp, check, hs, options.rounds, options.margin, certificate,
                                       [norm.normalised(P, 0) for P in Ps]), delta)


@one_blas_thread
def robust_hold_limit(
    loops: LoopSet | Sequence[SampledDataSystem],
    resolution: float | None = None,
    *,
    upper: float | None = None,
    h_max: float | None = None,
    solver: str | None = DEFAULTS.solver,
    margin: float = DEFAULTS.margin,
    grid_size: int = DEFAULTS.grid_size,
    rounds: int = DEFAULTS.rounds,
    budget: int = DEFAULTS.budget,
    time_limit: float | None = DEFAULTS.time_limit,
) -> CertifiedHoldLimit:
    """Largest ``delta`` on the grid ``k * resolution`` with one lifted certificate for every loop of a set.

    Parameters
    ----------
    loops : LoopSet or sequence of SampledDataSystem
    resolution : float, optional
        The grid (a hundredth of the decade of `upper` by default).
    upper : float, optional
        Upper bracket; by default the least exact periodic limit of the loops
        (no common certificate can exceed any loop's).
    h_max : float, optional
        Scan range of those exact limits.
    solver, margin, grid_size, rounds, budget
        As in :func:`robust_certificate`.
    time_limit : float, optional
        Seconds after which no new probe starts.

    Returns
    -------
    CertifiedHoldLimit
        With the certificate at ``delta`` (``Form.LIFTED_ROBUST``) and every probe.
    """
    loops = _loops(loops)
    if upper is None:
        upper = min(float(periodic_hold_limit(s, h_max=h_max)) for s in loops.systems)
    candidates: list[NDArray[np.float64]] = []

    def certify(delta: float) -> Certificate:
        cert = robust_certificate(loops, delta, grid_size=grid_size, solver=solver, margin=margin, rounds=rounds,
                                  budget=budget, candidates=candidates)
        if cert.certified:
            candidates[:] = [np.asarray(cert.matrices["P"])]
        return cert

    def empty(status: Status) -> Certificate:
        return RobustCertificate(status, 0.0, form=Form.LIFTED_ROBUST, loops=len(loops))

    return descending_search(certify, upper, resolution, loops.systems[0], unstable=loops.continuous_abscissa() >= 0,
                             empty=empty, probes=DESCENT_PROBES, time_limit=time_limit)


def _verify(norm: Normalisation, cert: Certificate, mats, margin: float, budget: int) -> tuple[Status, float]:
    families = [StaticFamily.of(s).cached() for s in norm.system.systems]
    got, bad, _ = _check(families, mats["P"], budget, norm.time(cert.delta), margin)
    return _status(got, bad, margin), got


def _normalise(loops) -> Normalisation:
    return robust_normalisation(_loops(loops))


# One quadratic form of the samples: x^T P x does not depend on the time unit.
LIFTED_ROBUST = Form.register(Form(
    "LIFTED_ROBUST",
    claim="lifted maps of a set of loops (one quadratic Lyapunov function common to all): stability of each of the "
          "{loops} loops of the set, and of any switching among them at the samples, for every sampling pattern with "
          "holds <= {delta}, no reaction delay; nothing is claimed for loops outside the set",
    rate_powers={"P": 0},
    applies_to="a LoopSet (static gains of one size, e.g. one road with several populations of drivers)",
    certificate="robust_certificate", search="robust_hold_limit", verify=_verify, normalise=_normalise))
