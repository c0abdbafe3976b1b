"""Lifted synthesis: a state feedback for every hold pattern in ``(0, delta]``, with a guaranteed cost.

With ``u = -K x_k`` held, ``x_{k+1} = Phi(h) x_k``, ``Phi(h) = I + h G(h) (A - B K)``
(:mod:`sampledata.lmi.lifted`). In ``Q = P^{-1}``, ``Y = K Q`` and
``Z = A Q - B Y`` the lifted decrease ``F_P(h) < 0``, multiplied by ``Q`` on both
sides, is ``G Z + Z^T G^T + h (G Z)^T Q^{-1} (G Z) < 0``, by Schur's complement
the LMI

    [[G Z + Z^T G^T, sqrt(h) (G Z)^T], [sqrt(h) G Z, -Q]] < 0,

linear in ``(Q, Y)`` and valid down to ``h = 0`` (the continuous Lyapunov
inequality). The guaranteed cost (:mod:`sampledata.lmi.guaranteed`) adds
``Q C(h) Q = [Q; -Y]^T (W(h) / h) [Q; -Y]``: with ``W(h) / h = F F^T`` a third
row and column ``F^T [Q; -Y]`` and ``-I``. The objectives:

* ``"max_margin"``: maximise ``t`` with every block ``<= -t I`` and ``t I <= Q <= I``;
* ``"cost"``: minimise ``trace(Z_c)`` with ``[[Z_c, X0^(1/2)], [X0^(1/2), Q]] >= 0``,
  so that ``trace(P X0) <= trace(Z_c)``.

One block per hold of a grid, solved by :func:`sampledata.lmi.dense.maximise`
(the unknown ``[Q; Y; Z_c]``); the gain ``K = Y Q^{-1}`` is then certified
independently of the synthesis: by :func:`~sampledata.lifted_certificate` on
the whole interval (``P = Q^{-1}`` as a candidate) and, for the cost, by
:func:`~sampledata.lmi.guaranteed.guaranteed_cost`. A gain that fails either
check is designed again on a finer grid.

:func:`expected_cost_design` minimises the expected cost under independent
random holds instead: ``E[Phi^T P Phi + S] <= P`` is one LMI in ``(Q, Y)``
with a row ``sqrt(w_i) Phi(h_i) Q`` per hold point;
:func:`~sampledata.random_hold_state_feedback` (in :mod:`sampledata.design`,
above the random-timing analyses that certify its gain) calls it.

Output feedback ``u = -K C x`` is not convex this way: ``Y = K C Q`` is a free
variable only if ``C Q = N C`` for some ``N``, a structure imposed on ``Q`` that
makes the design conservative, and not provided. A reaction delay makes the
gain act on part of the lifted state ``(x_k, u_{k-1})``: the same obstruction,
and there the structure fails outright. ``Y = [K, 0] Q`` is free for a block
diagonal ``Q``, but then ``V = x^T P_1 x + u^T P_2 u`` must decrease over a
hold as short as the delay, before the new instruction acts, which an open
loop that is not stable forbids (tried on the classic benchmark with holds
from the delay up: infeasible for delays of 0.1 and 0.3 s). What does reduce the delayed loop to this one exactly is a
predictor, ``u_k = -K (e^{A sigma} x_k + Gamma(sigma) u_{k-1})`` (the state
when ``u_k`` starts to act): a controller with memory, outside the static
gains designed here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..options import SYNTHESIS_DEFAULTS, CertifyOptions
from ..cost import discretised_weights
from ..errors import InvalidValueError, warn
from ..results import Certificate, Result, SolverStats, Status, Verifiable
from ..scaling import normalise
from ..system import SampledDataSystem, continuous_plant
from ..validation import as_matrix, as_positive, sym
from .dense import Block, Stacked
from .guaranteed import GuaranteedCost, guaranteed_cost
from ._rounds import Stop, finer_grid, refine_rounds
from ._static import held_integrals
from .lifted import lifted_certificate
from .recheck import closed_by, synthesis_certificate
from .solve import choose_solver, solve_blocks
from .._blas import one_blas_thread

__all__ = ["LiftedSynthesis", "lifted_state_feedback"]

# "max_margin" as in Cor. 1's lk_state_feedback; "margin" is the spelling of 0.1
_OBJECTIVES = ("max_margin", "cost")


@dataclass(frozen=True, repr=False)
class LiftedSynthesis(Result, Verifiable):
    """A gain designed from the lifted maps and its independent certificates (:func:`lifted_state_feedback`).

    Attributes
    ----------
    K : ndarray, shape (ninputs, nstates), or None
        Gain of ``u = -K x(t_k)``; None when the synthesis failed.
    delta : float
    objective : str
        ``"max_margin"`` or ``"cost"``.
    certificate : Certificate
        The lifted certificate of the closed loop at `delta` (``Form.LIFTED``),
        computed from the gain alone.
    cost : GuaranteedCost or None
        The verified bound for every hold pattern up to `delta` (``"cost"``; None for ``"max_margin"``).
    value : float
        The SDP's optimum (the margin ``t``, or the cost bound ``trace(Z_c)``): a solver claim only.
    grid : tuple of float
        The holds of the last synthesis SDP (s).
    stats : SolverStats or None
    """

    K: NDArray[np.float64] | None
    delta: float
    objective: str
    certificate: Certificate
    cost: GuaranteedCost | None = None
    value: float = math.nan
    grid: tuple[float, ...] = ()
    stats: SolverStats | None = field(default=None, compare=False)

    @property
    def certified(self) -> bool:
        """The gain is certified for every hold up to `delta` (and its cost bound verified, for ``"cost"``)."""
        return self.certificate.certified and (self.cost is None or self.cost.certified)

    @property
    def guaranteed_cost(self) -> float:
        """The verified cost bound (inf if none or not verified)."""
        return self.cost.bound if self.cost is not None and self.cost.certified else math.inf

    def recheck(self, loop: Any, *, margin: float, budget: int) -> LiftedSynthesis:
        """The design checked again: its lifted certificate and its cost bound, for the loop its gain closes.

        Parameters
        ----------
        loop : control.StateSpace or SampledDataSystem
            The plant (or the loop it closes with `K`).
        margin, budget
            As for :func:`~sampledata.verify_certificate`.

        Returns
        -------
        LiftedSynthesis
        """
        cert = synthesis_certificate(loop, self.K, self.certificate, margin, budget)
        if self.K is None or self.cost is None:
            return dataclasses.replace(self, certificate=cert)
        cost = self.cost.recheck(closed_by(loop, self.K), margin=margin, budget=budget)
        return dataclasses.replace(self, certificate=cert, cost=cost)

    def summary(self) -> str:
        """The design, its certificate and its cost bound, in a few lines.

        Returns
        -------
        str
        """
        head = f"LiftedSynthesis ({self.objective}) for every hold pattern up to {self.delta:g}"
        if self.K is None:
            return f"{head}: no gain\n  status: {self.certificate.message}"
        lines = [f"{head}: K of shape {self.K.shape}, largest entry {np.abs(self.K).max():.4g}",
                 f"  lifted certificate: {self.certificate.status.name} ({self.certificate.message})"]
        if self.cost is not None:
            lines.append(f"  guaranteed cost: {self.guaranteed_cost:.6g} ({self.cost.status.name})")
        if self.stats is not None:
            lines.append(f"  synthesis: {self.stats.summary()}")
        return "\n".join(lines)


def _factor(W: NDArray[np.float64]) -> NDArray[np.float64]:
    """``F`` with ``F F^T = W`` for a positive semidefinite ``W`` (its null directions dropped)."""
    w, V = np.linalg.eigh(sym(W))
    keep = w > 1e-12 * max(float(w[-1]), 1e-300)
    return V[:, keep] * np.sqrt(w[keep])


def _cost_rate(A, B, Qn, Rn, h: float) -> NDArray[np.float64]:
    """``W(h) / h = int_0^1 e^{M^T h u} diag(Q, R) e^{M h u} du`` (``diag(Q, R)`` at ``h = 0``)."""
    if h == 0:
        return scipy.linalg.block_diag(Qn, Rn)
    _, _, Qd, Rd, Nd = discretised_weights(A, B, Qn, Rn, h)
    return np.block([[Qd, Nd], [Nd.T, Rd]]) / h


def synthesis_blocks(A, B, hs, unknown: Stacked, *, weights=None, X0h=None) -> list[Block]:
    """The lifted synthesis LMIs on ``X = [Q; Y (; Z_c)]`` (module notes), normalised units.

    Parameters
    ----------
    A, B : ndarray
        The plant.
    hs : sequence of float
        Holds of the grid.
    unknown : Stacked
        ``[Q; Y]`` for the margin, ``[Q; Y; Z_c]`` for the cost.
    weights : tuple of ndarray, optional
        ``(Q, R)`` of the cost (None: the margin blocks, ``<= -t I``).
    X0h : ndarray, optional
        Square root of the initial covariance (the cost's bound block).

    Returns
    -------
    list of Block
    """
    n, m = B.shape
    p = unknown.rows
    AB = np.hstack([A, -B])
    J = np.diag(np.r_[np.ones(n), -np.ones(m)])
    blocks = []
    for h in hs:
        G = held_integrals(A, h)[0]
        F = None if weights is None else _factor(_cost_rate(A, B, weights[0], weights[1], h))
        r = 0 if F is None else F.shape[1]
        N = 2 * n + r
        U1, U2 = np.eye(n, N), np.eye(n, N, n)
        L1 = np.zeros((p, N))
        L1[:n + m] = AB.T @ G.T @ (U1 + math.sqrt(h) * U2)
        L2 = np.zeros((p, N))
        L2[:n] = U2
        if F is None:
            blocks.append(Block(((L1, U1, 2.0), (L2, U2, -1.0)), tau=1.0))
        else:
            L1[:n + m] += J @ F @ np.eye(r, N, 2 * n)
            C = np.zeros((N, N))
            C[2 * n:, 2 * n:] = np.eye(r)
            blocks.append(Block(((L1, U1, 2.0), (L2, U2, -1.0)), C=C))
    if weights is None:  # t I <= Q <= I
        I = np.eye(n)
        top = np.zeros((p, n))
        top[:n] = I
        return blocks + [Block(((top, I, 1.0),), C=I), Block(((top, I, -1.0),), tau=1.0)]
    return blocks + [_bound_block(n, m, p, X0h)]


@dataclass(frozen=True, eq=False)
class _Problem:
    """A plant, its cost and initial covariance in the normalised coordinates ``x = D z``, ``s = c t``."""

    plant: control.StateSpace
    d: NDArray[np.float64]
    c: float
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    weights: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    X0h: NDArray[np.float64] | None = None

    @classmethod
    def of(cls, plant, Q=None, R=None, X0=None) -> "_Problem":
        """Validated; ``Q`` and ``R`` together or neither (then no cost)."""
        plant = continuous_plant(plant)
        A = as_matrix(plant.A, "plant.A", square=True)
        n = A.shape[0]
        B = as_matrix(plant.B, "plant.B", rows=n)
        m = B.shape[1]
        norm = normalise(SampledDataSystem(plant, np.zeros((m, n))))
        d, c = norm.d, norm.c
        out = cls(plant, d, c, norm.system.A, B / d[:, None] / c)  # as scaling.rescaled, exact
        if Q is None or R is None:
            return out
        Qm = sym(as_matrix(Q, "Q", rows=n, cols=n, context="(nstates, nstates)"))
        Rm = sym(as_matrix(R, "R", rows=m, cols=m, context="(ninputs, ninputs)"))
        if np.linalg.eigvalsh(Rm)[0] <= 0:
            raise InvalidValueError("R must be symmetric positive definite")
        X = np.eye(n) if X0 is None else sym(as_matrix(X0, "X0", rows=n, cols=n, context="(nstates, nstates)"))
        # int x'Qx + u'Ru dt = int z'(DQD/c)z + u'(R/c)u ds; x0'P x0 = z0'(DPD)z0
        w, V = np.linalg.eigh(X / d[:, None] / d[None, :])
        return dataclasses.replace(out, weights=(Qm * d[:, None] * d[None, :] / c, Rm / c),
                                   X0h=(V * np.sqrt(np.maximum(w, 0.0))) @ V.T)

    @property
    def unknown(self) -> Stacked:
        """``[Q; Y]``, and ``Z_c`` below them with a cost."""
        n, m = self.B.shape
        return Stacked(((n, True), (m, False)) + (((n, True),) if self.weights is not None else ()), n)

    @property
    def goal(self) -> NDArray[np.float64]:
        """``-trace(Z_c)`` with a cost (nothing without: the margin ``t``)."""
        n, m = self.B.shape
        out = np.zeros((self.unknown.rows, n))
        if self.weights is not None:
            out[n + m:] = -np.eye(n)
        return out

    def gain(self, Qs: NDArray[np.float64], Y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``K = Y Q^-1`` and ``P = Q^-1`` in the user's coordinates (LinAlgError for a singular ``Q``)."""
        Qi = np.linalg.inv(Qs)
        K = (Y @ Qi) / self.d[None, :]
        K.setflags(write=False)
        return K, Qi / self.d[:, None] / self.d[None, :]


@one_blas_thread
def lifted_state_feedback(
    plant: control.StateSpace,
    delta: float,
    *,
    objective: str = "max_margin",
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    X0: ArrayLike | None = None,
    grid_size: int = SYNTHESIS_DEFAULTS.grid_size,
    solver: str | None = SYNTHESIS_DEFAULTS.solver,
    margin: float = SYNTHESIS_DEFAULTS.margin,
    rounds: int = SYNTHESIS_DEFAULTS.rounds,
    budget: int = SYNTHESIS_DEFAULTS.budget,
) -> LiftedSynthesis:
    """State feedback ``u = -K x(t_k)`` designed for every hold pattern in ``(0, delta]`` by the lifted maps.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant ``x' = A x + B u``.
    delta : float
        Longest hold, > 0.
    objective : {"max_margin", "cost"}, optional
        ``"max_margin"``: the largest lifted margin at `delta` (the name of
        :func:`~sampledata.lk_state_feedback`'s; ``"margin"``, the spelling of
        0.1, still works for one release with a :class:`DeprecationWarning`);
        ``"cost"``: the least guaranteed cost ``int x^T Q x + u^T R u dt`` over
        every hold pattern up to `delta` (`Q` and `R` required).
    Q : array_like, shape (nstates, nstates), optional
        State weight, symmetric positive semidefinite.
    R : array_like, shape (ninputs, ninputs), optional
        Input weight, symmetric positive definite.
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (identity by default): the cost is ``trace(P X0)``.
    grid_size : int, optional
        Holds of the first synthesis SDP, equally spaced on ``[0, delta]``; doubled in each further round.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who solves the synthesis SDP ("auto": the interior-point method of :mod:`sampledata.lmi.dense`)
        and proposes the certificates' matrices.
    margin : float, optional
        Verified margin of the certificates.
    rounds : int, optional
        SDP solves (syntheses) at most, each on a grid with every midpoint of the last added
        (:mod:`sampledata.options`).
    budget : int, optional
        Interval splits per check.

    Returns
    -------
    LiftedSynthesis
        The gain with its lifted certificate (and verified cost bound);
        ``certified`` only when every check passed.
    """
    delta = as_positive(delta, "delta")
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver, margin=margin)
    if objective == "margin":
        warn("lifted_state_feedback(objective='margin') is deprecated: objective='max_margin', as in "
             "lk_state_feedback", DeprecationWarning)
        objective = "max_margin"
    if objective not in _OBJECTIVES:
        raise InvalidValueError(f"objective must be one of {_OBJECTIVES}; got {objective!r}")
    if objective == "cost" and (Q is None or R is None):
        raise InvalidValueError("objective='cost' needs the weights Q and R")
    prob = _Problem.of(plant, Q, R, X0) if objective == "cost" else _Problem.of(plant)
    plant = prob.plant
    name = choose_solver(options.solver, prob.A.shape[0], dense=True)
    unknown = prob.unknown

    def propose(hs):
        blocks = synthesis_blocks(prob.A, prob.B, hs, unknown, weights=prob.weights, X0h=prob.X0h)
        failure, stats, Xs, t = solve_blocks(unknown, blocks, prob.goal, t_weight=1.0, solver=name)
        grid = tuple(h / prob.c for h in hs)
        if failure is not None or Xs is None:
            return Stop(LiftedSynthesis(None, delta, objective, Certificate(failure or Status.SOLVER_FAILED, delta),
                                        grid=grid, stats=stats))
        Qs, Y, *bound = unknown.split(Xs)
        try:
            K, P = prob.gain(Qs, Y)
        except np.linalg.LinAlgError:
            return Stop(LiftedSynthesis(None, delta, objective, Certificate(Status.SOLVER_FAILED, delta), grid=grid,
                                        stats=stats))
        return K, P, float(np.trace(bound[0])) if bound else float(t), grid, stats

    def check(proposal, hs):
        K, P, value, grid, stats = proposal
        sys = SampledDataSystem(plant, K)
        checks = dict(solver=options.solver, margin=options.margin, budget=options.budget)
        cert = lifted_certificate(sys, delta, candidates=[P], **checks)
        cost = None if Q is None or R is None or objective != "cost" else guaranteed_cost(
            sys, Q, R, delta, X0=X0, candidates=[P], **checks)
        return LiftedSynthesis(K, delta, objective, cert, cost, value, grid, stats), None

    hs = [float(h) for h in np.linspace(0.0, delta * prob.c, options.grid_size)]
    return refine_rounds(propose, check, hs, options.rounds, finer_grid)


def expected_blocks(A, B, hs, ws, unknown: Stacked, weights, X0h) -> list[Block]:
    """``E[Phi^T P Phi + S] <= P`` in ``(Q, Y)`` as one block, and the cost bound's block (normalised units).

    With ``Phi_i Q = [E_i, -Gamma_i] [Q; Y]`` and ``E[W(h)] = F F^T`` the block is
    ``[[Q, sqrt(w_i) (Phi_i Q)^T ..., [Q; -Y]^T F], [sqrt(w_i) Phi_i Q, Q, ...], ..., [F^T [Q; -Y], ..., I]] >= 0``.

    Parameters
    ----------
    A, B : ndarray
    hs, ws : sequence of float
        Hold points and probabilities.
    unknown : Stacked
        ``[Q; Y; Z_c]``.
    weights : tuple of ndarray
        ``(Q, R)``.
    X0h : ndarray
        Square root of the initial covariance.

    Returns
    -------
    list of Block
    """
    n, m = B.shape
    p, k = unknown.rows, len(hs)
    J = np.diag(np.r_[np.ones(n), -np.ones(m)])
    W = np.zeros((n + m, n + m))
    maps = []
    for h, w in zip(hs, ws):
        E, G, Qd, Rd, Nd = discretised_weights(A, B, weights[0], weights[1], h)
        W += w * np.block([[Qd, Nd], [Nd.T, Rd]])
        maps.append(math.sqrt(w) * np.hstack([E, -G]))
    F = _factor(W)
    r = F.shape[1]
    N = n * (k + 1) + r
    U = [np.eye(n, N, n * i) for i in range(k + 1)]
    L = np.zeros((p, N))
    L[:n + m] = sum(Phi.T @ Ui for Phi, Ui in zip(maps, U[1:])) + J @ F @ np.eye(r, N, n * (k + 1))
    terms = [(L, U[0], -2.0)]
    for Ui in U:
        Li = np.zeros((p, N))
        Li[:n] = Ui
        terms.append((Li, Ui, -1.0))
    C = np.zeros((N, N))
    C[n * (k + 1):, n * (k + 1):] = np.eye(r)
    return [Block(tuple(terms), C=C), _bound_block(n, m, p, X0h)]


def _bound_block(n: int, m: int, p: int, X0h) -> Block:
    """``[[Z_c, X0^(1/2)], [X0^(1/2), Q]] >= 0``: ``trace(Z_c) >= trace(Q^-1 X0)``."""
    V1, V2 = np.eye(n, 2 * n), np.eye(n, 2 * n, n)
    Lz, Lq = np.zeros((p, 2 * n)), np.zeros((p, 2 * n))
    Lz[n + m:] = V1
    Lq[:n] = V2
    C = np.zeros((2 * n, 2 * n))
    C[:n, n:], C[n:, :n] = X0h, X0h.T
    return Block(((Lz, V1, -1.0), (Lq, V2, -1.0)), C=C)


def expected_cost_design(plant: control.StateSpace, hs: NDArray[np.float64], ws: NDArray[np.float64], Q: ArrayLike,
                         R: ArrayLike, *, X0: ArrayLike | None = None, solver: str | None = None
                         ) -> tuple[NDArray[np.float64] | None, float, Status | None, SolverStats | None]:
    """The gain of least expected cost on quadrature points of the holds (the SDP of ``expected_blocks``).

    With independent holds, ``E[V(x_{k+1}) | x_k] - V(x_k) <= -E[cost of the hold]``
    if ``E[Phi(h)^T P Phi(h) + S(h)] <= P``: the expected cost is at most
    ``trace(P X0)``, and for a fixed gain the least such ``P`` gives it exactly.
    In ``Q = P^{-1}``, ``Y = K Q`` the condition is one LMI, so minimising the
    bound over ``(Q, Y)`` minimises the expected cost over the gain on the points.
    A solver's claim only: :func:`~sampledata.random_hold_state_feedback` proves what the gain does.

    Parameters
    ----------
    plant : control.StateSpace
    hs, ws : ndarray
        Hold points (s) and their probabilities.
    Q, R : array_like
        The continuous cost.
    X0 : array_like, optional
        Covariance of the initial state (identity by default).
    solver : str, optional

    Returns
    -------
    K : ndarray or None
        None when the solve failed.
    value : float
        The SDP's optimum ``trace(Z_c)`` (nan when it failed).
    failure : Status or None
    stats : SolverStats or None
    """
    prob = _Problem.of(plant, Q, R, X0)
    if prob.weights is None or prob.X0h is None:
        raise InvalidValueError("random_hold_state_feedback needs the weights Q and R")
    name = choose_solver(solver, prob.A.shape[0], dense=True)
    unknown = prob.unknown
    blocks = expected_blocks(prob.A, prob.B, [prob.c * h for h in hs], ws, unknown, prob.weights, prob.X0h)
    failure, stats, Xs, _ = solve_blocks(unknown, blocks, prob.goal, solver=name)
    if failure is not None or Xs is None:
        return None, math.nan, failure or Status.SOLVER_FAILED, stats
    Qs, Y, Zc = unknown.split(Xs)
    try:
        K, _ = prob.gain(Qs, Y)
    except np.linalg.LinAlgError:
        return None, math.nan, Status.SOLVER_FAILED, stats
    return K, float(np.trace(Zc)), None, stats
