"""State-feedback synthesis: the H2-optimal gain by SDP or by Riccati."""

from __future__ import annotations

import control
import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_matrix
from ..errors import InvalidValueError, TimeDomainError, UnstableLoopError
from .solve import neg_def, pos_def, solve

__all__ = ["h2_state_feedback"]


def h2_state_feedback(
    plant: control.StateSpace,
    Q: ArrayLike,
    R: ArrayLike,
    H: ArrayLike | None = None,
    *,
    method: str = "riccati",
    solver: str = "CLARABEL",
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
    solver : str
        SDP solver for ``method="sdp"``.

    Returns
    -------
    K : ndarray, shape (ninputs, nstates)

    Raises
    ------
    UnstableLoopError
        If the SDP is infeasible or the gain does not stabilise the plant
        (for instance an uncontrollable marginal mode).
    """
    if not isinstance(plant, control.StateSpace) or not control.isctime(plant):
        raise TimeDomainError("plant must be a continuous-time control.StateSpace")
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
        X = cp.Variable((n, n), symmetric=True)
        Y = cp.Variable((m, m), symmetric=True)
        Z = cp.Variable((m, n))
        AX = A @ X - B @ Z
        cons = [neg_def(AX + AX.T + Hm @ Hm.T, 0.0), pos_def(cp.bmat([[Y, Z], [Z.T, X]]), 0.0), pos_def(X, 1e-9)]
        problem = cp.Problem(cp.Minimize(cp.trace(Qm @ X) + cp.trace(Rm @ Y)), cons)
        # The gain is Z X^{-1}: tight tolerances keep it within 1e-6 of Riccati's.
        tight = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12} if solver == "CLARABEL" else {}
        failure, stats = solve(problem, solver, **tight)
        if failure is not None:
            raise UnstableLoopError(f"the H2 SDP gave no gain: {failure.message} ({stats.raw_status})")
        K = np.linalg.solve(X.value.T, Z.value.T).T
    else:
        raise InvalidValueError(f"method must be 'riccati' or 'sdp'; got {method!r}")
    alpha = np.max(np.linalg.eigvals(A - B @ K).real)
    if alpha >= 0:
        raise UnstableLoopError(f"the H2 gain does not stabilise the plant (max Re eig = {alpha:.3g})")
    return K
