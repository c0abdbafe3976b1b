"""Design for a hold: the sampled-data LQ regulator (MATLAB's ``lqrd``) and the cheapest certified gain.

:func:`lqrd` is the discrete LQ regulator of the exact discretisation of the
plant and its continuous cost (:func:`~sampledata.cost.discretised_weights`):
the gain that minimises the continuous cost, intersample behaviour included,
among all inputs held for ``h``. :func:`design_for_hold` answers "which gain,
certified for every hold up to ``hold``, costs least at that hold?" (its cost:
:func:`~sampledata.cost.held_cost`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .cost import discretised_weights, held_cost
from .errors import HoldLimitWarning, IllConditionedError, InvalidValueError, UnstableLoopError, warn
from .exact import periodic_hold_limit
from .lmi import (GuaranteedCost, LiftedSynthesis, guaranteed_cost, lifted_certificate, lifted_state_feedback,
                  lk_certificate)
from .lmi.recheck import closed_by, synthesis_certificate
from .results import AnswerKind, Certificate, Result, Status, Verifiable
from .system import SampledDataSystem, continuous_plant
from .random_design import RandomHoldSynthesis, random_hold_state_feedback
from .validation import as_matrix, as_positive, sym
from ._blas import one_blas_thread

# the random-hold design is its own module; listed here, as it was, so that sampledata.__all__ keeps its order
__all__ = ["LQRD", "HoldDesign", "lqrd", "design_for_hold", "RandomHoldSynthesis", "random_hold_state_feedback"]


@dataclass(frozen=True, repr=False)
class LQRD(Result):
    """The sampled-data LQ regulator of a continuous plant and cost (MATLAB's ``lqrd``).

    Attributes
    ----------
    K : ndarray, shape (ninputs, nstates)
        Optimal gain of ``u(t) = -K x(t_k)`` held for `h`.
    S : ndarray, shape (nstates, nstates)
        Riccati solution: the optimal cost from ``x_0`` is ``x_0^T S x_0``.
    E : ndarray, shape (nstates,)
        Eigenvalues of the held loop's lifted map ``Phi - Gamma K``.
    h : float
    Phi, Gamma, Qd, Rd, Nd : ndarray
        The exact discretisation (see :func:`discretised_weights`).
    """

    K: NDArray[np.float64]
    S: NDArray[np.float64]
    E: NDArray[np.complex128]
    h: float
    Phi: NDArray[np.float64]
    Gamma: NDArray[np.float64]
    Qd: NDArray[np.float64]
    Rd: NDArray[np.float64]
    Nd: NDArray[np.float64]

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.EXACT``: the exact discretisation and its discrete Riccati solution."""
        return AnswerKind.EXACT

    def summary(self) -> str:
        """The regulator's hold, gain and closed-loop spectral radius, in a few lines.

        Returns
        -------
        str
        """
        return (f"LQRD: sampled-data LQ regulator for the hold h = {self.h:g}\n"
                f"  K: shape {self.K.shape}, largest entry {np.abs(self.K).max():.4g}; "
                f"spectral radius of the held loop {np.abs(self.E).max():.4g}")


def _plant(plant: control.StateSpace | control.TransferFunction) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    plant = continuous_plant(plant)  # a transfer function as SampledDataSystem realises it (control.ss)
    A = as_matrix(plant.A, "plant.A", square=True)
    return A, as_matrix(plant.B, "plant.B", rows=A.shape[0])


@one_blas_thread
def lqrd(plant: control.StateSpace, Q: ArrayLike, R: ArrayLike, h: float, N: ArrayLike | None = None) -> LQRD:
    """Discrete LQ regulator for a continuous plant and cost under a zero-order hold (MATLAB's ``lqrd``).

    Minimises ``int_0^inf x^T Q x + 2 x^T N u + u^T R u dt`` over inputs held
    constant for `h`; the cost includes the behaviour between samples.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant ``x' = A x + B u``.
    Q : array_like, shape (nstates, nstates)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (ninputs, ninputs)
        Input weight, symmetric positive definite.
    h : float
        Hold length (sampling period), > 0.
    N : array_like, shape (nstates, ninputs), optional
        Cross weight.

    Returns
    -------
    LQRD
        The gain, the Riccati solution and the discretised weights.

    Raises
    ------
    UnstableLoopError
        If no stabilising held gain exists (the discrete Riccati equation has
        no stabilising solution).
    IllConditionedError
        If the Riccati solution fails its residual check (an unstable plant
        held so long that it grows by many orders of magnitude per hold).

    See Also
    --------
    control.lqr, control.dlqr, held_cost
    """
    A, B = _plant(plant)
    Phi, Gamma, Qd, Rd, Nd = discretised_weights(A, B, Q, R, h, N)
    try:
        S = sym(scipy.linalg.solve_discrete_are(Phi, Gamma, Qd, Rd, s=Nd))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise UnstableLoopError(f"no stabilising held LQ gain at h={h:g}: {exc}") from exc
    G = Rd + Gamma.T @ S @ Gamma
    K = np.asarray(np.linalg.solve(G, Gamma.T @ S @ Phi + Nd.T), dtype=np.float64)
    # The Riccati solver has no error estimate: check its answer.
    residual = Phi.T @ S @ Phi - S - (Phi.T @ S @ Gamma + Nd) @ K + Qd
    scale = max(float(np.linalg.norm(S, 2)), float(np.linalg.norm(Qd, 2)), 1e-300)
    if np.linalg.norm(residual, 2) > 1e-6 * scale or np.linalg.eigvalsh(S)[0] < -1e-8 * scale:
        raise IllConditionedError(
            f"the discrete Riccati equation at h={h:g} could not be solved accurately (relative residual "
            f"{np.linalg.norm(residual, 2) / scale:.2g}): the open-loop plant grows by about "
            f"{np.max(np.abs(np.linalg.eigvals(Phi))):.3g} over one hold")
    E = np.linalg.eigvals(Phi - Gamma @ K).astype(complex)
    if np.max(np.abs(E)) >= 1:
        raise UnstableLoopError(f"the held LQ gain at h={h:g} does not stabilise the held loop")
    for M in (K, S, Phi, Gamma, Qd, Rd, Nd, E):
        M.setflags(write=False)
    return LQRD(K, S, E, float(h), Phi, Gamma, Qd, Rd, Nd)


@dataclass(frozen=True, repr=False)
class HoldDesign(Result, Verifiable):
    """The lowest-cost certified gain for every hold up to `hold` (:func:`design_for_hold`).

    Attributes
    ----------
    K : ndarray or None
        The gain of ``u = -K x(t_k)``; None when no candidate was certified.
    hold : float
        Every hold up to it is certified.
    cost : float
        Its held cost (:func:`held_cost`) at the periodic hold `hold`.
    certificate : Certificate
        The certificate at `hold` (its ``form`` says which method).
    exact_periodic : float
        Its exact periodic hold limit.
    design_hold, scale : float
        The lqrd candidate: ``scale`` times the :func:`lqrd` gain designed for
        ``design_hold`` (nan for ``method="lifted"``).
    candidates : tuple of tuple
        Every lqrd candidate: ``(design_hold, scale, exact_periodic, cost, status)`` in cost order;
        status ``EXACT_BELOW_HOLD`` (skipped), a certificate status, or None (never examined:
        a cheaper one was certified; its exact limit is then nan).
    method : str
        ``"lqrd"`` or ``"lifted"``.
    guaranteed : GuaranteedCost or None
        The verified bound of the cost over every hold pattern up to `hold`
        (:func:`~sampledata.guaranteed_cost`; None without a gain).
    synthesis : LiftedSynthesis or None
        The lifted synthesis (``method="lifted"``): its certificate and cost
        bound are `certificate` and `guaranteed`.
    """

    K: NDArray[np.float64] | None
    hold: float
    cost: float
    certificate: Certificate
    exact_periodic: float
    design_hold: float
    scale: float
    candidates: tuple[tuple, ...] = field(default=())
    method: str = "lqrd"
    guaranteed: GuaranteedCost | None = None
    synthesis: LiftedSynthesis | None = None

    @property
    def certified(self) -> bool:
        return self.certificate.certified

    @property
    def delta(self) -> float:
        """The longest hold certified, as on a certificate (the field `hold`)."""
        return self.hold

    @property
    def guaranteed_cost(self) -> float:
        """The verified worst-case cost over every hold pattern up to `hold` (inf if none)."""
        return self.guaranteed.bound if self.guaranteed is not None and self.guaranteed.certified else math.inf

    def recheck(self, loop: Any, *, margin: float, budget: int) -> HoldDesign:
        """The design checked again: its certificate, its cost bound and its synthesis, for the loop its gain closes.

        Parameters
        ----------
        loop : control.StateSpace or SampledDataSystem
            The plant (or the loop it closes with `K`).
        margin, budget
            As for :func:`~sampledata.verify_certificate`.

        Returns
        -------
        HoldDesign
        """
        if self.K is not None and self.synthesis is not None:
            # a lifted design's certificate and bound are its synthesis's: checked once, there
            if self.synthesis.K is None or not np.array_equal(self.K, self.synthesis.K):
                return dataclasses.replace(self, certificate=dataclasses.replace(
                    self.certificate, status=Status.NOT_VERIFIED, spent=None))  # a gain that is not its design's
            synthesis = self.synthesis.recheck(closed_by(loop, self.K), margin=margin, budget=budget)
            return dataclasses.replace(self, certificate=synthesis.certificate, guaranteed=synthesis.cost,
                                       synthesis=synthesis)
        cert = synthesis_certificate(loop, self.K, self.certificate, margin, budget)
        if self.K is None:
            return dataclasses.replace(self, certificate=cert)
        guaranteed = None if self.guaranteed is None else self.guaranteed.recheck(
            closed_by(loop, self.K), margin=margin, budget=budget)
        return dataclasses.replace(self, certificate=cert, guaranteed=guaranteed)

    def summary(self) -> str:
        """The design asked for, the cheapest certified candidate and its cost, in a few lines.

        Returns
        -------
        str
        """
        if not self.certified:
            return (f"HoldDesign ({self.method}) for every hold up to {self.hold:g}: nothing certified "
                    f"({len(self.candidates)} candidates)\n  status: {self.certificate.message}")
        what = ("lifted guaranteed-cost synthesis" if self.method == "lifted"
                else f"{self.scale:g} x lqrd gain of the hold {self.design_hold:g}")
        return "\n".join([
            f"HoldDesign for every hold up to {self.hold:g}: {what}, held cost {self.cost:.4g}, "
            f"guaranteed cost {self.guaranteed_cost:.4g}",
            f"  claim: {self.certificate.claim}",
            f"  exact periodic limit {self.exact_periodic:.4g}; {len(self.candidates)} candidates"])


_METHODS = ("lqrd", "lifted")


@one_blas_thread
def design_for_hold(
    plant: control.StateSpace,
    Q: ArrayLike,
    R: ArrayLike,
    delta: float | None = None,
    *,
    method: str = "lqrd",
    certificate: str = "lk",
    design_holds: ArrayLike = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0),
    scales: ArrayLike = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08, 0.05, 0.03, 0.02, 0.01),
    solver: str | None = None,
    max_certificates: int = 12,
    hold: float | None = None,
) -> HoldDesign:
    """The lowest-cost gain certified for every (aperiodic) hold up to `delta`.

    ``method="lqrd"``: candidates ``s K_lqrd(d hold)`` for every design-hold
    factor ``d`` in `design_holds` and scale ``s`` in `scales`. Candidates
    stable at the periodic hold `hold` are sorted by their held cost there
    (:func:`held_cost`, identity covariance) and certified in that order,
    cheapest first, skipping those whose exact periodic limit is below `hold`
    (no certificate can reach it); the first certified is returned, so no
    cheaper candidate on the grid is certified. It is a design heuristic with
    an exact cost and a verified certificate, not a global optimum.

    ``method="lifted"``: the gain minimising the guaranteed cost, the bound of
    the cost over every hold pattern up to `delta`
    (:func:`~sampledata.lifted_state_feedback`), certified by the lifted maps.

    Either way the answer's worst-case bound (:func:`~sampledata.guaranteed_cost`)
    is returned beside its held cost at the periodic hold.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant.
    Q, R : array_like
        The continuous cost, as in :func:`lqrd`.
    delta : float
        Every hold up to this must be certified, > 0 (the longest hold, as a
        certificate's ``delta``); the cost is measured at the periodic hold `delta`.
    method : {"lqrd", "lifted"}, optional
        The design. ``"lk"`` (0.1's spelling of ``certificate="lk"``) warns.
    certificate : {"lk", "lifted"}, optional
        The certificate of the lqrd candidates: Prop. 2 or the lifted maps
        (tighter; both seconds for 39 states).
    design_holds : sequence of float, optional
        Factors of `hold` at which :func:`lqrd` designs.
    scales : sequence of float, optional
        Gain scales (values <= 1 lengthen the hold the loop tolerates).
    solver : str, optional
        LMI solver.
    max_certificates : int, optional
        Certificate attempts at most (the budget of the lqrd search).
    hold : float, optional
        Deprecated spelling of `delta` (0.1); warns.

    Returns
    -------
    HoldDesign
        ``K`` None (and a certificate saying why) when nothing within the budget is certified.

    Notes
    -----
    In 0.1 ``method`` named the certificate (``"lk"`` or ``"lifted"``); it now
    names the design, and ``method="lifted"`` is the lifted synthesis. 0.1's
    ``method="lk"`` still means ``certificate="lk"``, with a warning.
    """
    if hold is not None:
        warn("design_for_hold(..., hold=) is deprecated: the longest hold is delta, as on a certificate",
             DeprecationWarning)
        if delta is not None:
            raise InvalidValueError("pass delta or its deprecated spelling hold, not both")
        delta = hold
    if delta is None:
        raise InvalidValueError("delta, the longest hold to certify, is required")
    hold = as_positive(delta, "delta")
    if method == "lk":
        warn("design_for_hold(..., method='lk') is deprecated: method is the design ('lqrd' or "
                      "'lifted'), certificate='lk' the certificate", DeprecationWarning)
        method, certificate = "lqrd", "lk"
    if method not in _METHODS:
        raise InvalidValueError(f"method must be one of {_METHODS}; got {method!r}")
    if certificate not in ("lk", "lifted"):
        raise InvalidValueError(f"certificate must be 'lk' or 'lifted'; got {certificate!r}")
    if method == "lifted":
        return _lifted_design(plant, Q, R, hold, solver)
    if not isinstance(max_certificates, (int, np.integer)) or max_certificates < 1:
        raise InvalidValueError(f"max_certificates must be an integer >= 1; got {max_certificates!r}")
    factors = [as_positive(d, "design_holds[i]") for d in np.atleast_1d(np.asarray(design_holds, dtype=float))]
    gains = [as_positive(s, "scales[i]") for s in np.atleast_1d(np.asarray(scales, dtype=float))]
    found = []
    for d in factors:
        try:
            base = lqrd(plant, Q, R, d * hold).K
        except (UnstableLoopError, IllConditionedError):
            continue
        for s in gains:
            sys = SampledDataSystem(plant, s * base)
            cost = held_cost(sys, Q, R, hold)
            if math.isfinite(cost):
                found.append((cost, d * hold, s, sys))
    found.sort(key=lambda c: c[0])
    tried: list[tuple] = []
    certify = lk_certificate if certificate == "lk" else lifted_certificate
    attempts = 0
    for i, (cost, d, s, sys) in enumerate(found):
        if attempts >= max_certificates:
            break
        # No certificate for aperiodic holds can exceed the exact periodic limit.
        exact = _exact_quiet(sys)
        if exact < hold:
            tried.append((d, s, exact, cost, "EXACT_BELOW_HOLD"))
            continue
        attempts += 1
        cert = certify(sys, hold, solver=solver)
        tried.append((d, s, exact, cost, cert.status.name))
        if cert.certified:
            rest = tuple((c[1], c[2], math.nan, c[0], None) for c in found[i + 1:])
            bound = guaranteed_cost(sys, Q, R, hold, solver=solver)
            return HoldDesign(np.array(sys.K), hold, cost, cert, exact, d, s, tuple(tried) + rest, guaranteed=bound)
    none = Certificate(Status.NOT_FEASIBLE, hold)
    return HoldDesign(None, hold, math.inf, none, math.nan, math.nan, math.nan, tuple(tried))


def _lifted_design(plant, Q, R, hold: float, solver: str | None) -> HoldDesign:
    """``design_for_hold(method="lifted")``: the guaranteed-cost synthesis and its held cost."""
    res = lifted_state_feedback(plant, hold, objective="cost", Q=Q, R=R, solver=solver)
    if not res.certified or res.K is None:
        cert = res.certificate if not res.certificate.certified else Certificate(
            res.cost.status if res.cost is not None else Status.NOT_VERIFIED, hold)
        return HoldDesign(None, hold, math.inf, cert, math.nan, math.nan, math.nan, method="lifted", synthesis=res)
    sys = SampledDataSystem(plant, res.K)
    return HoldDesign(np.array(res.K), hold, held_cost(sys, Q, R, hold), res.certificate, _exact_quiet(sys),
                      math.nan, math.nan, method="lifted", guaranteed=res.cost, synthesis=res)


def _exact_quiet(sys: SampledDataSystem) -> float:
    # A candidate's scan cap or zero is expected here, not worth a warning.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HoldLimitWarning)
        return float(periodic_hold_limit(sys))
