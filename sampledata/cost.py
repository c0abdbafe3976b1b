"""The cost of a held loop: the discretised weights of a hold and the exact cost of a periodically held loop.

With ``u(t) = u_k`` held on ``[t_k, t_k + h)`` the continuous cost
``int x^T Q x + 2 x^T N u + u^T R u dt`` of one hold is a quadratic form in
``(x_k, u_k)``, and ``x_{k+1} = Phi x_k + Gamma u_k``. Van Loan's block
exponential gives both exactly (C. F. Van Loan, "Computing integrals involving
the matrix exponential", IEEE TAC 23(3), 1978)::

    expm([[-M^T, W], [0, M]] h) = [[*, G12], [0, F]],   M = [[A, B], [0, 0]],  W = [[Q, N], [N^T, R]],
    F = expm(M h) = [[Phi, Gamma], [0, I]],   [[Qd, Nd], [Nd^T, Rd]] = F^T G12 = int_0^h expm(M^T s) W expm(M s) ds.

:func:`held_cost` is the exact cost of any gain held periodically (with a
reaction delay too). The design (:mod:`sampledata.design`), the expected cost
under random holds (:mod:`sampledata.timing`) and the syntheses
(:mod:`sampledata.lmi`) build on these pieces; this module imports none of them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidValueError, warn
from .specs import Holds, TimingModes
from .system import SampledDataSystem
from .validation import as_matrix, as_positive, sym
from ._blas import one_blas_thread

__all__ = ["discretised_weights", "held_cost"]


def cost_weights(n: int, m: int, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None) -> NDArray[np.float64]:
    """The block ``[[Q, N], [N^T, R]]`` of a continuous cost, checked: ``R > 0`` and the block ``>= 0``."""
    Qm = sym(as_matrix(Q, "Q", rows=n, cols=n, context="(nstates, nstates)"))
    Rm = sym(as_matrix(R, "R", rows=m, cols=m, context="(ninputs, ninputs)"))
    Nm = np.zeros((n, m)) if N is None else as_matrix(N, "N", rows=n, cols=m, context="(nstates, ninputs)")
    W = np.block([[Qm, Nm], [Nm.T, Rm]])
    if np.linalg.eigvalsh(Rm)[0] <= 0:
        raise InvalidValueError("R must be symmetric positive definite")
    if np.linalg.eigvalsh(W)[0] < -1e-12 * max(1.0, float(np.linalg.norm(W, 2))):
        raise InvalidValueError("the cost [[Q, N], [N^T, R]] must be positive semidefinite")
    return W


@one_blas_thread
def discretised_weights(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, h: float, N: ArrayLike | None = None
) -> tuple[NDArray[np.float64], ...]:
    """The exact discretisation of a plant and its continuous cost under a hold of `h`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    Q : array_like, shape (n, n)
        State weight (symmetric).
    R : array_like, shape (m, m)
        Input weight (symmetric positive definite).
    h : float
        Hold length, > 0.
    N : array_like, shape (n, m), optional
        Cross weight of ``2 x^T N u``.

    Returns
    -------
    Phi, Gamma, Qd, Rd, Nd : ndarray
        ``x_{k+1} = Phi x_k + Gamma u_k`` and the cost of one hold,
        ``x_k^T Qd x_k + 2 x_k^T Nd u_k + u_k^T Rd u_k``.
    """
    Am = as_matrix(A, "A", square=True)
    n = Am.shape[0]
    Bm = as_matrix(B, "B", rows=n, context=f"to match A {Am.shape}")
    m = Bm.shape[1]
    h = as_positive(h, "h")
    W = cost_weights(n, m, Q, R, N)
    k = n + m
    M = np.zeros((k, k))
    M[:n, :n], M[:n, n:] = Am, Bm
    # Van Loan's formula multiplies e^{-M^T h} by e^{M h}: for an unstable plant held
    # long that cancels catastrophically (an indefinite "cost" at 45 s on the OVM ring).
    # So it is used on a short piece only, and the pieces are doubled up:
    # int_0^{2t} = int_0^t + F(t)^T (int_0^t) F(t), F(2t) = F(t)^2, sums of congruences.
    doublings = max(0, math.ceil(math.log2(max(h * float(np.linalg.norm(M, 1)), 1e-300))))
    tau = h / 2.0**doublings
    C = scipy.linalg.expm(np.block([[-M.T, W], [np.zeros((k, k)), M]]) * tau)
    F = C[k:, k:]
    Wd = sym(F.T @ C[:k, k:])
    for _ in range(doublings):
        Wd = sym(Wd + F.T @ Wd @ F)
        F = F @ F
    return F[:n, :n], F[:n, n:], Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


@one_blas_thread
def held_cost(
    sys: SampledDataSystem,
    Q: ArrayLike,
    R: ArrayLike,
    h: float,
    X0: ArrayLike | None = None,
    *,
    N: ArrayLike | None = None,
    reaction_delay: float = 0.0,
) -> float:
    """Exact infinite-horizon continuous cost of the loop held periodically for `h`.

    The arguments are in :func:`lqrd`'s order, ``(sys, Q, R, h)``. The order
    of 0.1, ``held_cost(sys, h, Q, R)``, still works for one release with a
    :class:`DeprecationWarning` where the shapes tell the two apart (a scalar
    second argument, and a matrix or a plant of more than one state behind
    it); a one-state plant with a scalar `Q` and a scalar `h` cannot be told
    apart, and the call is refused.

    ``J = E int_0^inf x^T Q x + 2 x^T N u + u^T R u dt`` with ``u = -K x(t_k)``,
    the intersample behaviour included, over initial states of covariance
    `X0`: ``J = trace(P X0)`` where ``P`` solves the discrete Lyapunov equation
    of the lifted loop with the discretised weights.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
        Built from a plant and a gain (``B`` and ``K`` are needed). For a
        :class:`DigitalLoop` the cost weighs the plant's state and the held
        controller output (``u_k = Lx x_k + Lc xc_k``), and the initial state is
        the plant's and the controller's.
    h : float
        Hold length, > 0.
    Q, R, N
        The continuous cost, as in :func:`lqrd` (of the plant's states and inputs).
    X0 : array_like, shape (nstates, nstates), optional
        Covariance of the initial state (identity by default); for a single
        initial state ``x0`` pass ``x0 x0^T``.
    reaction_delay : float, optional
        Each instruction acts this long after its sample (as in
        :func:`~sampledata.spectral_radius`); the input is zero until the first
        one acts. The cost of a hold then has two pieces, one per acting
        instruction, and the loop runs on the delayed lifted map.

    Returns
    -------
    float
        The cost; ``inf`` where the held loop is unstable (lifted spectral
        radius >= 1).
    """
    Q, R, h = _lqrd_order(sys, Q, R, h)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    B, L = sys.held_input("the held cost")
    nz, n = sys.nstates, B.shape[0]
    X = np.eye(nz) if X0 is None else sym(as_matrix(X0, "X0", rows=nz, cols=nz, context="(nstates, nstates)"))
    if sigma > 0:
        return _delayed_held_cost(sys, B, L, Q, R, N, h, sigma, X)
    Phi, Gamma, Qd, Rd, Nd = discretised_weights(sys.A, B, Q, R, h, N)
    Phi_cl = sys.closed_map(Phi, Gamma)
    if np.max(np.abs(np.linalg.eigvals(Phi_cl))) >= 1:
        return math.inf
    # (x_k, u_k) from the sampled state: the cost of a hold is a quadratic form of it
    E = np.vstack([np.eye(n, nz), L])
    return float(np.trace(_lyapunov_sum(Phi_cl, sym(E.T @ block_weight(Qd, Rd, Nd) @ E)) @ X))


def block_weight(Qd, Rd, Nd) -> NDArray[np.float64]:
    """``[[Qd, Nd], [Nd^T, Rd]]``."""
    return np.block([[Qd, Nd], [Nd.T, Rd]])


def _delayed_held_cost(sys, B, L, Q, R, N, h: float, sigma: float, X) -> float:
    """:func:`held_cost` with instructions acting `sigma` late, on the delayed lifted map.

    With ``sigma = d h + r`` the sampled state is ``z_k`` and the pending
    instructions ``u_{k-1}, ..., u_{k-d-1}`` (:func:`~sampledata.loop.delayed_map`);
    ``u_{k-d-1}`` acts on ``[t_k, t_k + r)`` and ``u_{k-d}`` (``L z_k`` when
    ``d = 0``) on ``[t_k + r, t_{k+1})``.
    """
    Phi_d = sys.delayed_lifted_matrix(h, sigma)
    if np.max(np.abs(np.linalg.eigvals(Phi_d))) >= 1:
        return math.inf
    nz, (n, m) = sys.nstates, B.shape
    size = Phi_d.shape[0]
    d = (size - nz) // m - 1
    r = max(sigma - d * h, 0.0)
    Ex = np.eye(n, size)
    slot = [np.eye(m, size, nz + i * m) for i in range(d + 1)]  # slot i holds u_{k-1-i}
    late = np.hstack([L, np.zeros((m, size - nz))]) if d == 0 else slot[d - 1]
    C = delayed_step_cost(sys.A, B, Q, R, N, h, r, Ex, slot[d], late)[0]
    X_full = np.zeros((size, size))
    X_full[:nz, :nz] = X  # nothing pending at the start: the input is zero until the first instruction acts
    return float(np.trace(_lyapunov_sum(Phi_d, C) @ X_full))


def delayed_step_cost(A, B, Q, R, N, h: float, r: float, Ex, old,
                       late) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The exact cost of one hold whose first `r` seconds run on an older instruction, and the state it ends in.

    The sampled state ``z`` gives ``x_k = Ex z``, the older instruction
    ``old z`` (acting on ``[t_k, t_k + r)``) and the later one ``late z`` (on
    ``[t_k + r, t_k + h)``); the cost ``int x^T Q x + 2 x^T N u + u^T R u dt``
    over the hold is ``z^T C z`` and ``x_{k+1} = X z``, both from the same
    exponentials.

    Parameters
    ----------
    A, B : ndarray
        The plant.
    Q, R, N
        The continuous cost, as in :func:`lqrd`.
    h, r : float
        The hold and the older instruction's share of it, ``0 <= r <= h``.
    Ex, old, late : ndarray
        Rows that read ``x_k`` and the two instructions from ``z``.

    Returns
    -------
    C : ndarray
        Symmetric.
    X : ndarray
        The rows of ``x_{k+1}``.
    """
    x_r, C = Ex, np.zeros((Ex.shape[1], Ex.shape[1]))
    if r > 0:  # the first piece, [t_k, t_k + r), under the older instruction
        Phi_r, Gamma_r, Qr, Rr, Nr = discretised_weights(A, B, Q, R, r, N)
        E1 = np.vstack([Ex, old])
        C += E1.T @ block_weight(Qr, Rr, Nr) @ E1
        x_r = Phi_r @ Ex + Gamma_r @ old
    if h > r:  # the rest of the hold under the later one (none when the delay fills the hold)
        Phi_h, Gamma_h, Qh, Rh, Nh = discretised_weights(A, B, Q, R, h - r, N)
        E2 = np.vstack([x_r, late])
        C += E2.T @ block_weight(Qh, Rh, Nh) @ E2
        x_r = Phi_h @ x_r + Gamma_h @ late
    return sym(C), x_r


def timing_last(func: str, Q: Any, R: Any, timing: Any) -> tuple[Any, Any, Any]:
    """``(Q, R, timing)`` of a cost call in either order; the old ``(timing, Q, R)`` (a timing value first) warns.

    Parameters
    ----------
    func : str
        The function's name, for the warning.
    Q, R, timing
        The arguments as passed, in the order ``(Q, R, timing)``.

    Returns
    -------
    Q, R, timing
    """
    if isinstance(Q, (Holds, TimingModes)) or hasattr(Q, "rvs"):  # a hold law where the state weight belongs
        warn(f"{func}(loop, holds, Q, R) is deprecated: the order is now {func}(loop, Q, R, holds), as "
             "in held_cost, guaranteed_cost and lqrd", DeprecationWarning)
        return R, timing, Q
    return Q, R, timing


def _lqrd_order(sys, Q, R, h):
    """``(Q, R, h)`` of a call in either order: 0.1's ``(h, Q, R)`` warns, an undecidable one is refused."""
    scalar = [np.ndim(x) == 0 for x in (Q, R, h)]
    if not scalar[0]:
        return Q, R, h
    if not scalar[2] or sys.A.shape[0] > 1:  # the old (sys, h, Q, R): h first, then matrices
        warn("held_cost(sys, h, Q, R) is deprecated: the order is now held_cost(sys, Q, R, h), as in lqrd",
             DeprecationWarning)
        return R, h, Q
    raise InvalidValueError("held_cost(sys, Q, R, h) with a scalar Q and a scalar h is ambiguous with the "
                            "deprecated order (sys, h, Q, R): pass Q as a 1 x 1 array")


def _lyapunov_sum(Phi: NDArray[np.float64], Qc: NDArray[np.float64], max_squarings: int = 128) -> NDArray[np.float64]:
    """``sum_k (Phi^k)^T Qc Phi^k`` by squaring (Smith's method) for ``rho(Phi) < 1``.

    Every step adds a congruence of a positive semidefinite matrix, so the sum
    stays positive semidefinite even where ``rho`` is close to 1 (where a direct
    Lyapunov solver can return an indefinite answer).
    """
    P, Pk = Qc, Phi
    for _ in range(max_squarings):
        if np.linalg.norm(Pk, 2) < 1e-17:
            break
        P = sym(P + Pk.T @ P @ Pk)
        Pk = Pk @ Pk
    return P
