"""State-feedback synthesis: the H2-optimal gain by SDP or by Riccati."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import as_matrix
from ..validation import as_positive
from ..errors import InvalidValueError, UnstableLoopError
from ..results import Certificate, Form, Result, SolverStats, Status, Verifiable
from ..system import SampledDataSystem, continuous_plant
from .krasovskii import lk_certificate
from .recheck import synthesis_certificate
from .solve import FEASIBILITY_EPS, H2_EPS, choose_solver, neg_def, pos_def, solve
from .._blas import one_blas_thread

__all__ = ["h2_state_feedback", "lk_state_feedback", "LKSynthesis"]


@one_blas_thread
def h2_state_feedback(
    plant: control.StateSpace,
    Q: ArrayLike,
    R: ArrayLike,
    H: ArrayLike | None = None,
    *,
    method: str = "riccati",
    solver: str | None = None,
) -> NDArray[np.float64]:
    """H2-optimal state feedback ``u = -K x`` for ``x' = A x + B u + H w``.

    The SDP (Li, Dong, Wu Eq. H2_obj, after Zheng et al. 2020)::

        min  tr(Q X) + tr(R Y)
        s.t. (A X - B Z) + (A X - B Z)^T + H H^T <= 0,
             [[Y, Z], [Z^T, X]] >= 0,  X > 0,      K = Z X^{-1}

    For state feedback the optimal gain does not depend on ``H``: it is the
    LQR gain of ``(A, B, Q, R)``, which ``method="riccati"`` (default, fast)
    returns. ``method="sdp"`` solves the program above.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant; only ``A`` and ``B`` are used.
    Q : array_like, shape (nstates, nstates)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (ninputs, ninputs)
        Input weight, symmetric positive definite.
    H : array_like, shape (nstates, nw), optional
        Disturbance input matrix; the identity by default.
    method : {"riccati", "sdp"}
    solver : str, optional
        SDP solver for ``method="sdp"`` (None: Clarabel, to tight tolerances).

    Returns
    -------
    K : ndarray, shape (ninputs, nstates)

    Raises
    ------
    UnstableLoopError
        If the SDP is infeasible or the gain does not stabilise the plant
        (for instance an uncontrollable marginal mode).
    """
    plant = continuous_plant(plant)  # a transfer function as SampledDataSystem realises it (control.ss)
    A = as_matrix(plant.A, "plant.A", square=True)
    n = A.shape[0]
    B = as_matrix(plant.B, "plant.B", rows=n)
    m = B.shape[1]
    Qm = as_matrix(Q, "Q", rows=n, cols=n, context="(nstates, nstates)")
    Rm = as_matrix(R, "R", rows=m, cols=m, context="(ninputs, ninputs)")
    Hm = np.eye(n) if H is None else as_matrix(H, "H", rows=n)
    if method == "riccati":
        try:
            K, _, _ = control.lqr(A, B, Qm, Rm)
        except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
            raise UnstableLoopError(f"no stabilising H2/LQR gain: {exc}") from exc
        K = np.asarray(K, dtype=float)
    elif method == "sdp":
        solver = "CLARABEL" if solver is None else solver
        X = cp.Variable((n, n), symmetric=True)
        Y = cp.Variable((m, m), symmetric=True)
        Z = cp.Variable((m, n))
        AX = A @ X - B @ Z
        cons = [neg_def(AX + AX.T + Hm @ Hm.T, 0.0), pos_def(cp.bmat([[Y, Z], [Z.T, X]]), 0.0), pos_def(X, H2_EPS)]
        problem = cp.Problem(cp.Minimize(cp.trace(Qm @ X) + cp.trace(Rm @ Y)), cons)
        # The gain is Z X^{-1}: tight tolerances keep it within 1e-6 of Riccati's.
        tight: dict[str, Any] = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12} \
            if solver == "CLARABEL" else {}
        failure, stats = solve(problem, solver, **tight)
        if failure is None and (X.value is None or Z.value is None):
            failure = Status.SOLVER_FAILED
        if failure is not None:
            raise UnstableLoopError(f"the H2 SDP gave no gain: {failure.message} ({stats.raw_status})")
        K = np.linalg.solve(np.asarray(X.value).T, np.asarray(Z.value).T).T
    else:
        raise InvalidValueError(f"method must be 'riccati' or 'sdp'; got {method!r}")
    alpha = np.max(np.linalg.eigvals(A - B @ K).real)
    if alpha >= 0:
        raise UnstableLoopError(f"the H2 gain does not stabilise the plant (max Re eig = {alpha:.3g})")
    return K


_OBJECTIVES = ("max_margin", "feasibility")


@dataclass(frozen=True, repr=False)
class LKSynthesis(Result, Verifiable):
    """A gain designed by Cor. 1 and its Prop. 2 re-certification.

    Attributes
    ----------
    K : ndarray, shape (ninputs, nstates), or None
        Gain of ``u = -K x(t_k)``; None when the design failed (``status``
        says why).
    certificate : Certificate
        Prop. 2 certificate of the closed loop at ``delta`` (re-solved, not
        taken from the design LMIs); for a failed design, the design's status.
    delta, epsilon : float
    objective : str
    design_margin : float
        The solver's margin ``t`` of the normalised design LMIs for
        ``objective="max_margin"`` (``nan`` otherwise); a solver claim only.
    stats : SolverStats
        Statistics of the design solve.
    """

    K: NDArray[np.float64] | None
    certificate: Certificate
    delta: float
    epsilon: float
    objective: str
    design_margin: float
    stats: SolverStats | None

    @property
    def certified(self) -> bool:
        return self.certificate.certified

    def recheck(self, loop: Any, *, margin: float, budget: int) -> LKSynthesis:
        """The design checked again: its Prop. 2 certificate of the loop its gain closes.

        Parameters
        ----------
        loop : control.StateSpace or SampledDataSystem
            The plant (or the loop it closes with `K`).
        margin, budget
            As for :func:`~sampledata.verify_certificate`.

        Returns
        -------
        LKSynthesis
            With the certificate of the fresh check (not certified without a gain).
        """
        return dataclasses.replace(self, certificate=synthesis_certificate(loop, self.K, self.certificate,
                                                                           margin, budget))

    def summary(self) -> str:
        """The design asked for, its outcome and the re-certification, in a few lines.

        Returns
        -------
        str
        """
        head = (f"LKSynthesis (Cor. 1, {self.objective}, epsilon = {self.epsilon:g}) for holds up to "
                f"{self.delta:g}: " + ("gain designed" if self.K is not None else "no gain"))
        lines = [head]
        if self.K is not None:
            lines.append(f"  K: shape {self.K.shape}, largest entry {np.abs(self.K).max():.4g}")
        lines.append("  re-certified: " + self.certificate.summary().replace("\n", "\n  "))
        return "\n".join(lines)

    @property
    def status(self) -> Status:
        """The certificate's status: why there is no (certified) gain, if there is none."""
        return self.certificate.status

    @property
    def designed(self) -> bool:
        """True when the design LMIs gave a gain (certified or not)."""
        return self.K is not None


@one_blas_thread
def lk_state_feedback(
    plant: control.StateSpace,
    delta: float,
    epsilon: float = 1.0,
    *,
    objective: str = "max_margin",
    solver: str | None = None,
) -> LKSynthesis:
    """Cor. 1: a state feedback whose hold may last up to `delta`, certified.

    The corollary's LMIs in ``Pb > 0, Ub > 0, Q, L`` (from Prop. 2 with
    ``P3 = epsilon P2``, ``Q = P2^{-1}``) are written for ``u = +K x`` with
    ``K = L Q^{-1}``; this function returns the gain of ``u = -K x``, i.e.
    ``-L Q^{-1}``. (The paper's first LMI prints ``eps Q^T A^T + L^T B^T`` in
    its off-diagonal block; the congruence gives ``eps (Q^T A^T + L^T B^T)``,
    as its second LMI has, and that is what is solved.)

    Cor. 1 is a feasibility problem, so its gain depends on the solver's path.
    ``objective="max_margin"`` (default) makes it well defined: the LMIs are
    homogeneous, so bound the variables (``||Q|| <= 1``, ``||L|| <= 1``,
    ``Pb, Ub <= I``) and maximise the margin ``t`` with every LMI ``<= -t I``
    and ``Pb, Ub >= t I``: the most robust point of the design set, which
    exists iff the corollary is feasible. (Minimising a gain bound instead is
    ill posed: the infimum sits at the edge of stabilisation.)
    ``objective="feasibility"`` is the paper's plain problem.

    Every returned gain is re-certified with :func:`lk_certificate` at `delta`.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous-time plant (``A``, ``B`` used).
    delta : float
        Design hold length ``Delta_in``, > 0.
    epsilon : float
        Cor. 1's tuning parameter (the paper uses 1), > 0.
    objective : {"max_margin", "feasibility"}, optional
    solver : {"auto", "CLARABEL", "SCS"}, optional

    Returns
    -------
    LKSynthesis
        When the design fails, ``K`` is None and ``status`` says why.

    Raises
    ------
    TimeDomainError
        If `plant` is not continuous-time.
    InvalidValueError
        For an unknown `objective` or a non-positive `delta` or `epsilon`.
    """
    plant = continuous_plant(plant)  # a transfer function as SampledDataSystem realises it (control.ss)
    if objective not in _OBJECTIVES:
        raise InvalidValueError(f"objective must be one of {_OBJECTIVES}; got {objective!r}")
    delta, epsilon = as_positive(delta, "delta"), as_positive(epsilon, "epsilon")
    A = as_matrix(plant.A, "plant.A", square=True)
    n = A.shape[0]
    B = as_matrix(plant.B, "plant.B", rows=n)
    m = B.shape[1]
    Pb = cp.Variable((n, n), symmetric=True)
    Ub = cp.Variable((n, n), symmetric=True)
    Q = cp.Variable((n, n))
    L = cp.Variable((m, n))
    AQ = A @ Q + B @ L
    Phi = AQ + AQ.T
    X = Pb - Q + epsilon * AQ.T
    BL = B @ L
    N1 = cp.bmat([[Phi, X], [X.T, -epsilon * (Q + Q.T) + delta * Ub]])
    N2 = cp.bmat([[Phi, X, -delta * BL], [X.T, -epsilon * (Q + Q.T), -delta * epsilon * BL],
                  [(-delta * BL).T, (-delta * epsilon * BL).T, -delta * Ub]])
    if objective == "max_margin":
        t = cp.Variable()
        eye = np.eye(n)
        cons = [neg_def(N1, t), neg_def(N2, t), pos_def(Pb, t), pos_def(Ub, t), Pb << eye, Ub << eye,
                pos_def(cp.bmat([[eye, Q], [Q.T, eye]]), 0.0),
                pos_def(cp.bmat([[np.eye(m), L], [L.T, eye]]), 0.0)]
        problem = cp.Problem(cp.Maximize(t), cons)
    else:
        t = None
        eps = FEASIBILITY_EPS
        cons = [neg_def(N1, eps), neg_def(N2, eps), pos_def(Pb, eps), pos_def(Ub, eps)]
        problem = cp.Problem(cp.Minimize(0), cons)
    failure, stats = solve(problem, choose_solver(solver, n))
    if failure is None and t is not None and not (t.value is not None and t.value > 0):
        failure = Status.NOT_FEASIBLE
    if failure is not None or Q.value is None or L.value is None:
        return LKSynthesis(None, Certificate(failure or Status.SOLVER_FAILED, delta, stats=stats, form=Form.PROP2),
                           delta, epsilon, objective, float("nan"), stats)
    K = -np.linalg.solve(Q.value.T, L.value.T).T
    sys = SampledDataSystem(plant, K)
    cert = lk_certificate(sys, delta, solver=solver)
    margin = float(t.value) if t is not None and t.value is not None else float("nan")
    return LKSynthesis(K, cert, delta, epsilon, objective, margin, stats)
