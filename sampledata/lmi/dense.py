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
path-following method with Mehrotra's predictor-corrector, from a starting
point scaled to the objective and the constraints' norms (SDPT3's form). Its
answer only ever *proposes* ``P``: the callers verify it in numpy.

The lifted synthesis has several unknowns (``Q``, ``Y = K Q`` and a cost
bound), stacked as one matrix ``X`` of pieces with the same columns
(:class:`Stacked`), and blocks ``C - sum_r c_r sym(L_r^T X R_r) - tau t I``
of different sizes (:class:`Block`). :func:`maximise` runs the same method
with the Schur complement on the flat entries of ``X``: for terms ``r, s`` of
a block it is a sum of two Kronecker products, from ``R_r W L_s^T``,
``R_s W L_r^T``, ``R_r W R_s^T`` and ``L_s W L_r^T``, summed over all term pairs
by one matrix product, then gathered onto the coordinates (``svec`` on a
symmetric piece). The 39-state ring's guaranteed-cost synthesis (1,599
coordinates, ten blocks of 118 rows) takes about 13 s, where Clarabel is
stopped by its 900 s limit (``benchmarks/RESULTS-synthesis.txt``).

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

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .._blas import blas_threads_for
from .._symmetric import Svec
from ..errors import InvalidValueError

__all__ = ["Block", "Congruence", "DenseSolution", "Stacked", "StackedSolution", "max_margin", "maximise"]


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
        ``"optimal"`` (gap and residuals below the tolerance), ``"early"``
        (stopped at a fraction of the margin's upper bound, as asked),
        ``"inaccurate"`` (stalled or out of iterations above it), ``"infeasible"``
        (the primal objective diverged: no point satisfies the LMIs) or ``"failed"``.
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
        self._H: NDArray[np.float64] | None = None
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

    def schur(self, sv: Svec, W):
        """The Schur complement ``sum_j A_j^*(W_j A_j(.) W_j)`` on ``(svec P, t)``."""
        m = sv.m
        r, s = self.pairs[:, 0], self.pairs[:, 1]
        Wp = W[self.owner[r]]
        LW, RW = self.L[r] @ Wp, self.R[r] @ Wp
        Lt, Rt = self.L[s].transpose(0, 2, 1), self.R[s].transpose(0, 2, 1)
        k = (self.c[r] * self.c[s] / 2)[:, None, None]
        V = np.concatenate([k * (RW @ Rt), k * (RW @ Lt)])
        U = np.concatenate([LW @ Lt, LW @ Rt])
        # one buffer for every iteration (each call overwrites it; the caller factorises it in place):
        # a fresh 200 MB array at 99 states costs as much in page faults as filling it
        if self._H is None or self._H.shape != (m + 1, m + 1):
            self._H = np.empty((m + 1, m + 1))
        H = self._H
        sv.kron_gather(V, U, out=H)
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


@dataclass(frozen=True)
class Block:
    """One LMI block ``C - sum_r c_r (L_r^T X R_r + R_r^T X^T L_r) / 2 - tau t I >= 0`` of a stacked unknown ``X``.

    Attributes
    ----------
    terms : tuple of (L, R, c)
        ``L`` of shape (rows of X, N), ``R`` of shape (columns of X, N), ``c`` real.
    tau : float
        Coefficient of ``t I`` (every block 0: no ``t``).
    C : ndarray, shape (N, N), or None
        Constant term (None: zero).
    """

    terms: tuple[tuple[NDArray[np.float64], NDArray[np.float64], float], ...]
    tau: float = 0.0
    C: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not self.terms:
            raise InvalidValueError("a Block needs at least one term")
        N = self.terms[0][0].shape[1]
        for i, (L, R, _) in enumerate(self.terms):
            if L.ndim != 2 or R.ndim != 2 or L.shape[1] != N or R.shape[1] != N:
                raise InvalidValueError(f"terms[{i}] has shapes {L.shape}, {R.shape}; both need {N} columns")
        if self.C is not None and np.shape(self.C) != (N, N):
            raise InvalidValueError(f"C has shape {np.shape(self.C)}; expected ({N}, {N})")

    @property
    def size(self) -> int:
        return self.terms[0][0].shape[1]


@dataclass(frozen=True)
class Stacked:
    """The unknown ``X = [X_1; X_2; ...]`` of :func:`maximise`: pieces of ``cols`` columns, symmetric or not.

    Attributes
    ----------
    pieces : tuple of (int, bool)
        Each piece's rows and whether it is symmetric (then rows == cols).
    cols : int
    """

    pieces: tuple[tuple[int, bool], ...]
    cols: int

    def __post_init__(self) -> None:
        for i, (rows, symmetric) in enumerate(self.pieces):
            if rows < 1 or (symmetric and rows != self.cols):
                raise InvalidValueError(f"pieces[{i}] = ({rows}, {symmetric}): a symmetric piece is "
                                        f"{self.cols} x {self.cols}, every piece has a row")

    @property
    def rows(self) -> int:
        return sum(r for r, _ in self.pieces)

    def offsets(self) -> list[int]:
        """The first row of each piece.

        Returns
        -------
        list of int
        """
        return [sum(r for r, _ in self.pieces[:i]) for i in range(len(self.pieces))]

    def split(self, X: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """The pieces of a stacked value.

        Parameters
        ----------
        X : ndarray, shape (rows, cols)

        Returns
        -------
        list of ndarray
        """
        return [X[o:o + r] for o, (r, _) in zip(self.offsets(), self.pieces)]

    def coordinates(self) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
        """Where each coordinate of the unknown sits in the flat entries of ``X``.

        A symmetric piece has the orthonormal ``svec`` basis (``Svec``);
        a general piece one coordinate per entry.

        Returns
        -------
        pos1, pos2 : ndarray of int
            Coordinate ``i`` puts ``w[0, i]`` at the flat entry ``pos1[i]`` and
            ``w[1, i]`` at ``pos2[i]`` (zero for a general piece).
        w : ndarray, shape (2, ncoordinates)
        """
        q = self.cols
        pos1, pos2, w1, w2 = [], [], [], []
        for o, (rows, symmetric) in zip(self.offsets(), self.pieces):
            if symmetric:
                sv = Svec(q)
                pos1.append((o + sv.ia) * q + sv.ib)
                pos2.append((o + sv.ib) * q + sv.ia)
                w1.append(sv.scale)
                w2.append(sv.scale)
            else:
                flat = (o + np.arange(rows))[:, None] * q + np.arange(q)[None, :]
                pos1.append(flat.ravel())
                pos2.append(flat.ravel())
                w1.append(np.ones(flat.size))
                w2.append(np.zeros(flat.size))
        return (np.concatenate(pos1), np.concatenate(pos2), np.stack([np.concatenate(w1), np.concatenate(w2)]))


@dataclass(frozen=True)
class StackedSolution:
    """What :func:`maximise` returns.

    Attributes
    ----------
    status : str
        As in :class:`DenseSolution`.
    X : ndarray, shape (rows, cols)
        The stacked unknown (symmetric pieces symmetric).
    t : float
        The margin (nan without one).
    objective : float
        ``<G, X> + b_t t`` at the answer.
    iterations : int
    gap, infeasibility, wall_time : float
    """

    status: str
    X: NDArray[np.float64]
    t: float
    objective: float
    iterations: int
    gap: float
    infeasibility: float
    wall_time: float


class _StackedOperator:
    """:class:`Block` groups of one size each, on the coordinates of a :class:`Stacked` unknown (and ``t``)."""

    def __init__(self, unknown: Stacked, blocks: Sequence[Block], objective: NDArray[np.float64], t_weight: float):
        self.unknown = unknown
        self.p, self.q = unknown.rows, unknown.cols
        self.pos1, self.pos2, self.w = unknown.coordinates()
        self.margin = any(b.tau != 0 for b in blocks)
        self.m = self.pos1.size
        sizes = sorted({b.size for b in blocks})
        self.groups = [[b for b in blocks if b.size == N] for N in sizes]
        for b in blocks:
            for i, (L, R, _) in enumerate(b.terms):
                if L.shape[0] != self.p or R.shape[0] != self.q:
                    raise InvalidValueError(f"a term has L {L.shape} and R {R.shape}; expected ({self.p}, N) "
                                            f"and ({self.q}, N) for the unknown")
        self.C = [np.array([np.zeros((b.size, b.size)) if b.C is None else np.asarray(b.C, dtype=float)
                            for b in g]) for g in self.groups]
        self.b = self.to_coordinates(np.asarray(objective, dtype=float))
        if self.margin:
            self.b = np.append(self.b, t_weight)

    def to_coordinates(self, G: NDArray[np.float64]) -> NDArray[np.float64]:
        """The coordinates' gradient of ``<G, X>`` (the adjoint of :meth:`stacked`)."""
        g = G.ravel()
        return self.w[0] * g[self.pos1] + self.w[1] * g[self.pos2]

    def stacked(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        v = y[:self.m]
        flat = np.zeros(self.p * self.q)
        np.add.at(flat, self.pos1, self.w[0] * v)
        np.add.at(flat, self.pos2, self.w[1] * v)
        return flat.reshape(self.p, self.q)

    def t(self, y) -> float:
        return float(y[self.m]) if self.margin else 0.0

    def apply(self, y):
        X, t = self.stacked(y), self.t(y)
        out = []
        for g in self.groups:
            N = g[0].size
            A = np.zeros((len(g), N, N))
            for j, b in enumerate(g):
                for L, R, c in b.terms:
                    M = L.T @ X @ R
                    A[j] += c / 2 * (M + M.T)
                A[j] += b.tau * t * np.eye(N)
            out.append(A)
        return out

    def adjoint(self, Z):
        G = np.zeros((self.p, self.q))
        tr = 0.0
        for g, Zg in zip(self.groups, Z):
            for b, Zj in zip(g, Zg):
                for L, R, c in b.terms:
                    G += c * (L @ Zj @ R.T)
                tr += b.tau * float(np.trace(Zj))
        y = self.to_coordinates(G)
        return np.append(y, tr) if self.margin else y

    def schur(self, W):
        """``sum_j A_j^*(W_j A_j(.) W_j)`` from one product of rank ``2 (term pairs)`` on the flat entries of X.

        For terms ``r, s`` of one block, ``<sym(L_r^T E R_r), W sym(L_s^T F R_s) W>`` for
        ``E = e_i e_j^T``, ``F = e_k e_l^T`` is
        ``c_r c_s ((R_r W L_s^T)_jk (R_s W L_r^T)_li + (R_r W R_s^T)_jl (L_s W L_r^T)_ki) / 2``.
        """
        p, q = self.p, self.q
        A1, A2, U, V = [], [], [], []
        tW = np.zeros((p, q))
        ttt = 0.0
        for g, Wg in zip(self.groups, W):
            for b, Wj in zip(g, Wg):
                LW = [L @ Wj for L, _, _ in b.terms]
                RW = [R @ Wj for _, R, _ in b.terms]
                for r, (Lr, Rr, cr) in enumerate(b.terms):
                    for s, (Ls, Rs, cs) in enumerate(b.terms):
                        k = cr * cs / 2
                        A1.append(k * (RW[r] @ Ls.T))
                        A2.append(RW[s] @ Lr.T)
                        U.append(k * (RW[r] @ Rs.T))
                        V.append(LW[s] @ Lr.T)
                if b.tau:
                    WW = b.tau * (Wj @ Wj)
                    for L, R, c in b.terms:
                        tW += c * (L @ WW @ R.T)
                    ttt += b.tau * float(np.trace(WW))
        T1 = (np.array(A1).reshape(len(A1), -1).T @ np.array(A2).reshape(len(A2), -1)).reshape(q, p, q, p)
        T2 = (np.array(U).reshape(len(U), -1).T @ np.array(V).reshape(len(V), -1)).reshape(q, q, p, p)
        Hg = (T1.transpose(3, 0, 1, 2) + T2.transpose(3, 0, 2, 1)).reshape(p * q, p * q)
        pos, w = (self.pos1, self.pos2), self.w
        H = sum(w[a][:, None] * w[c][None, :] * Hg[np.ix_(pos[a], pos[c])] for a in range(2) for c in range(2))
        if not self.margin:
            return H
        out = np.zeros((self.m + 1, self.m + 1))
        out[:self.m, :self.m] = H
        out[:self.m, self.m] = out[self.m, :self.m] = self.to_coordinates(tW)
        out[self.m, self.m] = ttt
        return out


def maximise(unknown: Stacked, blocks: Sequence[Block], objective: NDArray[np.float64], *, t_weight: float = 0.0,
             tol: float = 1e-8, max_iter: int = 80) -> StackedSolution:
    """Maximise ``<objective, X> + t_weight t`` subject to every :class:`Block` of a stacked unknown ``X``.

    The interior-point method of :func:`max_margin` with the Schur complement
    of several matrix unknowns (the lifted synthesis: ``Q``, ``Y = K Q`` and a
    cost bound).

    Parameters
    ----------
    unknown : Stacked
        The pieces of ``X``.
    blocks : sequence of Block
        The LMIs; blocks may differ in size. The problem must have a finite optimum.
    objective : ndarray, shape (rows, cols)
        ``G`` of the linear objective ``<G, X>`` (only its symmetric part
        counts on a symmetric piece).
    t_weight : float, optional
        Weight of the margin ``t`` (used by the blocks with ``tau != 0``).
    tol, max_iter
        As in :func:`max_margin`.

    Returns
    -------
    StackedSolution
        The proposed point; the caller must verify it.
    """
    op = _StackedOperator(unknown, blocks, objective, t_weight)
    status, y, it, gap, infeas, wall = _interior_point(op, tol, max_iter)
    return StackedSolution(status, op.stacked(y), op.t(y) if op.margin else math.nan, float(op.b @ y), it, gap,
                           infeas, wall)


class _CongruenceOperator:
    """The LMIs of one symmetric ``P`` and ``t`` (:class:`Congruence` blocks) on ``y = (svec P, t)``."""

    def __init__(self, blocks: Sequence[Congruence]):
        self.stack = _Stack(blocks)
        self.sv = Svec(self.stack.n)
        self.C = [self.stack.C]
        self.b = np.zeros(self.sv.m + 1)
        self.b[-1] = 1.0

    def apply(self, y):
        return [self.stack.apply(self.sv.mat(y[:-1]), y[-1])]

    def adjoint(self, Z):
        P_part, t_part = self.stack.adjoint(Z[0])
        return np.append(self.sv.vec(P_part), t_part)

    def schur(self, W):
        return self.stack.schur(self.sv, W[0])


def max_margin(blocks: Sequence[Congruence], *, tol: float = 1e-8, max_iter: int = 80,
               early: float = 0.0) -> DenseSolution:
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
    early : float, optional
        In ``[0, 1)``: stop ("early") at the first iterate with ``t > 0``, both
        residuals small and ``t`` at least this fraction of the primal
        objective (the margin's upper bound); 0 solves to the optimum.

    Returns
    -------
    DenseSolution
        The proposed ``P`` and ``t``; the caller must verify them.
    """
    if not 0 <= early < 1:
        raise InvalidValueError(f"early must be in [0, 1); got {early!r}")
    op = _CongruenceOperator(blocks)
    status, y, it, gap, infeas, wall = _interior_point(op, tol, max_iter, early)
    return DenseSolution(status, op.sv.mat(y[:-1]), float(y[-1]), it, gap, infeas, wall)


#: A primal objective this many times the data's norm: the LMIs are infeasible (their dual unbounded).
DIVERGED = 1e12


def _interior_point(op, tol: float, max_iter: int, early: float = 0.0):
    """Maximise ``b^T y`` subject to ``C_g - A_g(y) >= 0`` for every group of stacked blocks of `op`.

    With ``early > 0``, stop at the first iterate whose objective is positive and at
    least `early` times the primal objective, both residuals small.

    Returns ``(status, y, iterations, gap, infeasibility, wall time)``.
    """
    start = time.perf_counter()
    eye = [np.broadcast_to(np.eye(C.shape[1]), C.shape).copy() for C in op.C]
    normC = 1.0 + float(np.sqrt(sum(np.vdot(C, C) for C in op.C)))
    b = op.b
    # SDPT3's starting point: X large enough for b against the constraint norms, S for C and A
    normA = np.sqrt(np.maximum(np.diag(op.schur(eye)), 0.0))
    size = max(C.shape[1] for C in op.C)
    xi = max(10.0, math.sqrt(size), size * float(np.max((1 + np.abs(b)) / (1 + normA))))
    eta = max(10.0, math.sqrt(size), float(np.max(normA)), normC - 1.0)
    X, S = [xi * E for E in eye], [eta * E for E in eye]
    y = np.zeros(b.size)
    N = sum(C.shape[0] * C.shape[1] for C in op.C)
    status, gap, infeas, it = "inaccurate", np.inf, np.inf, 0
    for it in range(1, max_iter + 1):
        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                rp = b - op.adjoint(X)
                Rd = [C - Sg - Ag for C, Sg, Ag in zip(op.C, S, op.apply(y))]
                pobj, dobj = sum(float(np.vdot(C, Xg)) for C, Xg in zip(op.C, X)), float(b @ y)
                mu = sum(float(np.vdot(Xg, Sg)) for Xg, Sg in zip(X, S)) / N
                gap = abs(pobj - dobj) / (1 + abs(pobj) + abs(dobj))
                dual = float(np.sqrt(sum(np.vdot(R, R) for R in Rd))) / normC
                infeas = max(float(np.linalg.norm(rp)), dual)
                # only the dual point y is used: the primal residual, which the
                # ill-conditioned Schur complement inflates near the optimum, need only be small
                if gap < tol and dual < tol and infeas < np.sqrt(tol):
                    status = "optimal"
                    break
                if early and dobj > 0 and dobj >= early * pobj and dual < tol and infeas < np.sqrt(tol):
                    status = "early"
                    break
                if -pobj > DIVERGED * normC:
                    # the primal ray of an infeasible dual: no point satisfies the LMIs
                    status = "infeasible"
                    break
                dy, newX, newS, ap, ad = _step(op, X, S, rp, Rd, mu)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError):
            # near a degenerate optimum (t* = 0, P = 0 when nothing is certifiable) the scaling
            # breaks down: the last iterate is the answer
            status = "failed" if it == 1 else "inaccurate"
            break
        X, S, y = newX, newS, y + ad * dy
        if max(ap, ad) < 1e-10:
            break
    return status, y, it, float(gap), float(infeas), time.perf_counter() - start


def _step(op, X, S, rp, Rd, mu: float):
    """One Mehrotra predictor-corrector step with the Nesterov-Todd scaling (SDPT3's form)."""
    scalings = [_nt_scaling(Xg, Sg) for Xg, Sg in zip(X, S)]
    W = [G @ G.transpose(0, 2, 1) for G, _ in scalings]
    H = op.schur(W)
    H[np.diag_indices_from(H)] += 1e-14 * np.trace(H) / H.shape[0]
    with blas_threads_for(H.shape[0]):  # the one factorisation large enough for threads to pay
        factor = scipy.linalg.cho_factor(H, overwrite_a=True)

    def direction(Rc):
        rhs = rp - op.adjoint([R - Wg @ D @ Wg for R, Wg, D in zip(Rc, W, Rd)])
        with blas_threads_for(H.shape[0]):
            dy = scipy.linalg.cho_solve(factor, rhs)
        dS = [D - Ag for D, Ag in zip(Rd, op.apply(dy))]
        dX = [_sym(R - Wg @ D @ Wg) for R, Wg, D in zip(Rc, W, dS)]
        return (dy, dX, dS, min(_max_step(Xg, D) for Xg, D in zip(X, dX)),
                min(_max_step(Sg, D) for Sg, D in zip(S, dS)))

    dy, dX, dS, ap, ad = direction([-Xg for Xg in X])
    N = sum(Xg.shape[0] * Xg.shape[1] for Xg in X)
    ahead = sum(float(np.vdot(Xg + ap * a, Sg + ad * b)) for Xg, a, Sg, b in zip(X, dX, S, dS))
    sigma = min(1.0, (ahead / (mu * N)) ** max(1.0, 3 * min(ap, ad) ** 2))
    # corrector: lambda o (dX~ + dS~) = sigma mu I - lambda^2 - dX~ o dS~ in the scaled space
    Rc = []
    for (G, lam), a, b in zip(scalings, dX, dS):
        Gi = np.linalg.inv(G)
        tX, tS = Gi @ a @ Gi.transpose(0, 2, 1), G.transpose(0, 2, 1) @ b @ G
        eye = np.eye(G.shape[1])
        R = sigma * mu * eye - lam[:, :, None] ** 2 * eye - _sym(tX @ tS)
        Rc.append(G @ (2 * R / (lam[:, :, None] + lam[:, None, :])) @ G.transpose(0, 2, 1))
    dy, dX, dS, ap, ad = direction(Rc)
    gamma = 0.9 + 0.09 * min(ap, ad)
    ap, ad = min(1.0, gamma * ap), min(1.0, gamma * ad)
    newX, newS = [Xg + ap * a for Xg, a in zip(X, dX)], [Sg + ad * b for Sg, b in zip(S, dS)]
    for M in newX + newS:
        np.linalg.cholesky(M)  # LinAlgError if a step left the cone
    return dy, newX, newS, ap, ad
