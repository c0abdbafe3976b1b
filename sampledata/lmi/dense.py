"""A dense interior-point method for one family of LMIs: sums of congruences of one matrix ``P``.

The lifted certificates solve

    maximise t  subject to  C_j - A_j(P) - tau_j t I >= 0,   j = 1..k,
    A_j(P) = sum_r c_r (L_r^T P R_r + R_r^T P L_r) / 2,

with one symmetric ``n x n`` unknown ``P`` and a scalar ``t``. Every block
depends densely on all ``m = n (n + 1) / 2`` entries of ``P``, which makes
general sparse solvers fill in (Clarabel: about 4 s an iteration at 39
states). Here the Schur complement of the Nesterov-Todd direction is formed
from the symmetrised Kronecker algebra (Todd, Toh and Tutuncu 1998,
SIAM J. Optim. 8(3)): with the scaling ``W_j`` of block ``j``,

    A_j^* (W_j A_j(.) W_j) = sum_{r,s} c_r c_s (L_r W L_s^T (*) R_r W R_s^T + L_r W R_s^T (*) R_r W L_s^T) / 2,

so one matrix product of rank ``2 (number of term pairs)`` per block gives
all ``m^2`` entries: about ``n^4`` flops a term instead of ``m n^3`` for a
column-by-column adjoint. The method is the infeasible primal-dual
path-following method with Mehrotra's predictor-corrector (SDPT3's form). Its
answer only ever *proposes* ``P``: the callers verify it in numpy.

Why a hand-written method (issue 21, ``benchmarks/bench_solver.py``, recorded in
``benchmarks/RESULTS-solver.txt``): on the lifted SDP of the OVM ring, one solve
takes 0.08 s at 15 states, 2.7 s at 39 and 50 s at 99 (stopped inaccurate
there, its ``P`` verified). CVXOPT's ``conelp`` with a KKT solver built on this
same Schur complement takes 2.2 times as long at 15 and 39 states, needs four
iterative-refinement steps to converge at all, and fails at 99 states after
565 s; with its own QR-based KKT it needs ``G`` dense (6.1 times as long at 39
states, 2.4 GB at 99). Clarabel through cvxpy stops inaccurate at 15 and 39
states (its SCS fallback: 0.95 s and 328 s); SDPA took about 40 s at 39
states. The rule was to use a library within 1.5 times: none is.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import InvalidValueError

__all__ = ["Congruence", "DenseSolution", "max_margin"]


@dataclass(frozen=True)
class Congruence:
    """One LMI block ``C - sum_r c_r (L_r^T P R_r + R_r^T P L_r) / 2 - tau t I >= 0``.

    Attributes
    ----------
    terms : tuple of (L, R, c)
        ``L``, ``R`` of shape (n, n) and the real coefficient ``c``.
    tau : float
        Coefficient of ``t I``.
    C : ndarray, shape (n, n), or None
        Constant term (None: zero).
    """

    terms: tuple[tuple[NDArray[np.float64], NDArray[np.float64], float], ...]
    tau: float = 0.0
    C: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not self.terms:
            raise InvalidValueError("a Congruence needs at least one term")
        n = self.terms[0][0].shape[0]
        for i, (L, R, _) in enumerate(self.terms):
            if L.shape != (n, n) or R.shape != (n, n):
                raise InvalidValueError(f"terms[{i}] has shapes {L.shape}, {R.shape}; expected ({n}, {n})")


@dataclass(frozen=True)
class DenseSolution:
    """What :func:`max_margin` returns.

    Attributes
    ----------
    status : str
        ``"optimal"`` (gap and residuals below the tolerance),
        ``"inaccurate"`` (stalled or out of iterations above it) or ``"failed"``.
    P : ndarray, shape (n, n)
    t : float
    iterations : int
    gap, infeasibility : float
        Relative duality gap and the larger relative residual at the end
        ("optimal" needs the dual residual below the tolerance and the primal
        one below its square root).
    wall_time : float
    """

    status: str
    P: NDArray[np.float64]
    t: float
    iterations: int
    gap: float
    infeasibility: float
    wall_time: float


class _Svec:
    """``svec`` of symmetric matrices (off-diagonal entries times sqrt 2) and its index tables."""

    def __init__(self, n: int):
        self.n = n
        self.ia, self.ib = np.triu_indices(n)
        self.m = self.ia.size
        self.s = np.where(self.ia == self.ib, 1.0, np.sqrt(2.0))
        self.scale = np.where(self.ia == self.ib, 0.5, 1 / np.sqrt(2.0))  # E_p = scale_p (e_a e_b' + e_b e_a')

    def vec(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        return X[self.ia, self.ib] * self.s

    def mat(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        X = np.zeros((self.n, self.n))
        X[self.ia, self.ib] = v / self.s
        return X + np.triu(X, 1).T

    def kron_gather(self, V: NDArray[np.float64], U: NDArray[np.float64]) -> NDArray[np.float64]:
        """The matrix of ``sum_t U_t (*) V_t`` in this basis from ``V``, ``U`` of shape (terms, n, n).

        ``(U (*) V)(K) = (V K U^T + U K V^T) / 2``; entry ``((a,b), (c,d))`` is
        ``scale scale (V_ac U_bd + V_ad U_bc + V_bc U_ad + V_bd U_ac)``.
        """
        n = self.n
        T = (V.reshape(-1, n * n).T @ U.reshape(-1, n * n)).reshape(n, n, n, n)  # T[a,c,b,d] = sum V_ac U_bd
        Y = T[self.ia, :, self.ib, :] + T[self.ib, :, self.ia, :]
        H = Y[:, self.ia, self.ib] + Y[:, self.ib, self.ia]
        return H * np.outer(self.scale, self.scale)


class _Stack:
    """All blocks as stacked arrays, so that every step is a batched numpy call."""

    def __init__(self, blocks: Sequence[Congruence]):
        n = blocks[0].terms[0][0].shape[0]
        for j, b in enumerate(blocks):
            if b.terms[0][0].shape[0] != n:
                raise InvalidValueError(f"blocks[{j}] is {b.terms[0][0].shape[0]} x ...; every block must be {n} x {n}")
        self.k, self.n = len(blocks), n
        self.L = np.array([L for b in blocks for L, _, _ in b.terms])
        self.R = np.array([R for b in blocks for _, R, _ in b.terms])
        self.c = np.array([c for b in blocks for _, _, c in b.terms], dtype=float)
        self.owner = np.array([j for j, b in enumerate(blocks) for _ in b.terms])
        self.tau = np.array([b.tau for b in blocks], dtype=float)
        self.C = np.array([np.zeros((n, n)) if b.C is None else np.asarray(b.C, dtype=float) for b in blocks])
        # every ordered pair of terms of one block, for the Schur complement
        self.pairs = np.array([(r, s) for r in range(self.c.size) for s in range(self.c.size)
                               if self.owner[r] == self.owner[s]])

    def _per_block(self, X):
        out = np.zeros((self.k, self.n, self.n))
        np.add.at(out, self.owner, self.c[:, None, None] * _sym(X))
        return out

    def apply(self, P, t):
        """Every block's ``A_j(P) + tau_j t I``, shape (k, n, n)."""
        return self._per_block(self.L.transpose(0, 2, 1) @ P @ self.R) + (self.tau * t)[:, None, None] * np.eye(self.n)

    def adjoint(self, Z):
        """``(sum_j A_j^*(Z_j), sum_j tau_j tr Z_j)`` for symmetric ``Z`` of shape (k, n, n)."""
        X = self.L @ Z[self.owner] @ self.R.transpose(0, 2, 1)
        return np.einsum("t,tij->ij", self.c, _sym(X)), float(self.tau @ np.trace(Z, axis1=1, axis2=2))

    def schur(self, sv: _Svec, W):
        """The Schur complement ``sum_j A_j^*(W_j A_j(.) W_j)`` on ``(svec P, t)``."""
        m = sv.m
        r, s = self.pairs[:, 0], self.pairs[:, 1]
        Wp = W[self.owner[r]]
        LW, RW = self.L[r] @ Wp, self.R[r] @ Wp
        Lt, Rt = self.L[s].transpose(0, 2, 1), self.R[s].transpose(0, 2, 1)
        k = (self.c[r] * self.c[s] / 2)[:, None, None]
        V = np.concatenate([k * (RW @ Rt), k * (RW @ Lt)])
        U = np.concatenate([LW @ Lt, LW @ Rt])
        H = np.zeros((m + 1, m + 1))
        H[:m, :m] = sv.kron_gather(V, U)
        P_part, t_part = self.adjoint(self.tau[:, None, None] * (W @ W))
        H[:m, m] = H[m, :m] = sv.vec(P_part)
        H[m, m] = t_part
        return H


def _nt_scaling(X, S):
    """``G`` and ``lambda`` with ``G^T S G = G^{-1} X G^{-T} = diag(lambda)`` (stacked); ``W = G G^T``."""
    L = np.linalg.cholesky(X)
    d, Q = np.linalg.eigh(L.transpose(0, 2, 1) @ S @ L)
    lam = np.sqrt(np.maximum(d, 1e-300))
    return (L @ Q) / np.sqrt(lam)[:, None, :], lam


def _max_step(X, dX) -> float:
    """Largest ``alpha <= 1`` with ``X + alpha dX >= 0`` for every block (stacked)."""
    L = np.linalg.cholesky(X)
    Y = np.linalg.solve(L, np.linalg.solve(L, dX).transpose(0, 2, 1))
    low = float(np.linalg.eigvalsh((Y + Y.transpose(0, 2, 1)) / 2)[:, 0].min())
    return 1.0 if low >= -1.0 else -1.0 / low


def _sym(X):
    return (X + X.transpose(0, 2, 1)) / 2


def max_margin(blocks: Sequence[Congruence], *, tol: float = 1e-8, max_iter: int = 80) -> DenseSolution:
    """Maximise ``t`` subject to every block ``C_j - A_j(P) - tau_j t I >= 0``.

    Parameters
    ----------
    blocks : sequence of Congruence
        The LMI blocks, all ``n x n``. The problem must have a finite optimum
        (for instance through a block ``I - P >= 0`` and a block ``P - t I >= 0``).
    tol : float, optional
        Relative gap and residuals at which the solve stops ``"optimal"``.
    max_iter : int, optional
        Interior-point iterations at most.

    Returns
    -------
    DenseSolution
        The proposed ``P`` and ``t``; the caller must verify them.
    """
    start = time.perf_counter()
    st = _Stack(blocks)
    n, k = st.n, st.k
    sv = _Svec(n)
    m = sv.m
    X = np.broadcast_to(np.eye(n), (k, n, n)).copy()
    S = X * max(1.0, float(np.linalg.norm(st.C)))
    y = np.zeros(m + 1)
    N = n * k
    normC = 1.0 + float(np.linalg.norm(st.C))

    def A_of(v):
        return st.apply(sv.mat(v[:m]), v[m])

    def A_adj(Z):
        P_part, t_part = st.adjoint(Z)
        return np.append(sv.vec(P_part), t_part)

    b = np.zeros(m + 1)
    b[m] = 1.0
    status, gap, infeas, it = "inaccurate", np.inf, np.inf, 0
    for it in range(1, max_iter + 1):
        rp = b - A_adj(X)
        Rd = st.C - S - A_of(y)
        pobj, dobj = float(np.vdot(st.C, X)), float(y[m])
        mu = float(np.vdot(X, S)) / N
        gap = abs(pobj - dobj) / (1 + abs(pobj) + abs(dobj))
        infeas = max(float(np.linalg.norm(rp)), float(np.linalg.norm(Rd)) / normC)
        # only the dual point (P, t) is used: the primal residual, which the
        # ill-conditioned Schur complement inflates near the optimum, need only be small
        if gap < tol and float(np.linalg.norm(Rd)) / normC < tol and infeas < np.sqrt(tol):
            status = "optimal"
            break
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                dy, newX, newS, ap, ad = _step(st, sv, X, S, rp, Rd, mu, A_of, A_adj)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            # near a degenerate optimum (t* = 0, P = 0 when nothing is certifiable) the scaling
            # breaks down: the last iterate is the answer
            status = "failed" if it == 1 else "inaccurate"
            break
        X, S, y = newX, newS, y + ad * dy
        if max(ap, ad) < 1e-10:
            break
    return DenseSolution(status, sv.mat(y[:m]), float(y[m]), it, float(gap), float(infeas),
                         time.perf_counter() - start)


def _step(st: _Stack, sv: _Svec, X, S, rp, Rd, mu: float, A_of, A_adj):
    """One Mehrotra predictor-corrector step with the Nesterov-Todd scaling (SDPT3's form)."""
    n, m = st.n, sv.m
    G, lam = _nt_scaling(X, S)
    W = G @ G.transpose(0, 2, 1)
    H = st.schur(sv, W)
    H[np.diag_indices_from(H)] += 1e-14 * np.trace(H) / (m + 1)
    factor = scipy.linalg.cho_factor(H)

    def direction(Rc):
        dy = scipy.linalg.cho_solve(factor, rp - A_adj(Rc - W @ Rd @ W))
        dS = Rd - A_of(dy)
        dX = _sym(Rc - W @ dS @ W)
        return dy, dX, dS, _max_step(X, dX), _max_step(S, dS)

    dy, dX, dS, ap, ad = direction(-X)
    N = X.shape[0] * n
    sigma = min(1.0, (float(np.vdot(X + ap * dX, S + ad * dS)) / (mu * N)) ** max(1.0, 3 * min(ap, ad) ** 2))
    # corrector: lambda o (dX~ + dS~) = sigma mu I - lambda^2 - dX~ o dS~ in the scaled space
    Gi = np.linalg.inv(G)
    tX, tS = Gi @ dX @ Gi.transpose(0, 2, 1), G.transpose(0, 2, 1) @ dS @ G
    eye = np.eye(n)
    R = sigma * mu * eye - lam[:, :, None] ** 2 * eye - _sym(tX @ tS)
    D = 2 * R / (lam[:, :, None] + lam[:, None, :])
    dy, dX, dS, ap, ad = direction(G @ D @ G.transpose(0, 2, 1))
    gamma = 0.9 + 0.09 * min(ap, ad)
    ap, ad = min(1.0, gamma * ap), min(1.0, gamma * ad)
    newX, newS = X + ap * dX, S + ad * dS
    np.linalg.cholesky(newX), np.linalg.cholesky(newS)  # LinAlgError if a step left the cone
    return dy, newX, newS, ap, ad
