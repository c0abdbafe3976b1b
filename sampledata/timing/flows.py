"""A held loop's lifted map as one matrix exponential: ``Phi(h) = E e^{N h} T + F``.

Between samples the plant's state and the held signal obey ``xi' = N xi`` with
``N = [[A, X], [0, 0]]``, from ``xi(0) = T z_k``; the plant's rows of
``z_{k+1}`` are ``E xi(h)`` and the rest (a digital controller's own state)
``F z_k``:

* a loop with a held input (:meth:`~sampledata.HeldLoop.held_input` gives ``B``
  and ``u_k = L z_k``): ``X = B``, ``T = [E_x; L]`` (``E_x`` reads the plant's
  states from ``z``), ``F = closed_map(0, 0)``;
* ``x' = A x + A1 x(t_k)`` given by its matrices only: ``X = A1``, ``T = [I; I]``.

With a reaction delay ``tau`` (a static gain, every delay at most every hold)
the samples are ``z_k = (x_k, u_{k-1})`` and the input switches at ``tau``, so
``Phi(h, tau) = E e^{N h} (T0 + e^{-N tau} T1) + F`` with ``T0 = I`` and
``T1 = [[0, 0], [L, -I]]``: the switch ``u_k - u_{k-1}`` moved back to the
start of the hold through ``e^{-N tau}``.

The flow's coordinates are balanced by powers of two (the plant's states by
``scipy.linalg.matrix_balance``, the held signal to the plant's scale), which
changes no map: only the panel widths and the growth bounds of
:mod:`.enclose` see them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import InvalidValueError, MissingDataError
from ..loop import HeldLoop
from ..system import SampledDataSystem
from .growth import Growth, checked_expm, flow_growth


@dataclass(frozen=True, eq=False)
class LoopFlow:
    """``Phi(h, tau) = E e^{N h} (T + e^{-N tau} T1) + F`` (``T1`` None without a delay).

    Attributes
    ----------
    N : ndarray, shape (k, k)
        ``[[A, X], [0, 0]]`` in balanced coordinates (``A``, ``X`` its blocks).
    T, E, F : ndarray
    T1 : ndarray or None
        The input's switch at the reaction delay.
    n : int
        The plant's states.
    d : ndarray
        The flow's balancing, ``xi = d * xi_b``.
    """

    N: NDArray[np.float64]
    T: NDArray[np.float64]
    E: NDArray[np.float64]
    F: NDArray[np.float64]
    n: int
    T1: NDArray[np.float64] | None = None
    d: NDArray[np.float64] | None = None

    @property
    def nz(self) -> int:
        return self.T.shape[1]

    @property
    def A(self) -> NDArray[np.float64]:
        return self.N[:self.n, :self.n]

    @property
    def X(self) -> NDArray[np.float64]:
        return self.N[:self.n, self.n:]

    @functools.cached_property
    def growth(self) -> list[Growth]:
        """Bounds of ``||e^{N t}||`` for ``t >= 0``."""
        return flow_growth(self.A, self.X)

    def start(self, tau: float | None = None) -> NDArray[np.float64]:
        """``T + e^{-N tau} T1`` (``T`` without a delay)."""
        if self.T1 is None or tau is None:
            return self.T
        return self.T + checked_expm(-self.N * tau) @ self.T1

    def phi(self, h: float, tau: float | None = None) -> NDArray[np.float64]:
        """The lifted map ``Phi(h)`` (or ``Phi(h, tau)``)."""
        return self.E @ checked_expm(self.N * h) @ self.start(tau) + self.F

    def phis(self, h: NDArray[np.float64], tau: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """``Phi(h_i, tau_i)`` for arrays of holds (and delays), shape (len(h), nz, nz)."""
        E = checked_expm(self.N[None] * np.asarray(h, dtype=float)[:, None, None])
        start = self.T if self.T1 is None or tau is None else self.T + checked_expm(
            -self.N[None] * np.asarray(tau, dtype=float)[:, None, None]) @ self.T1
        return self.E @ E @ start + self.F

    def weight(self, W: NDArray[np.float64]) -> NDArray[np.float64]:
        """A cost weight ``[[Q, N], [N^T, R]]`` on ``(x, u)`` in the flow's coordinates: ``D W D``."""
        d = np.ones(self.N.shape[0]) if self.d is None else self.d
        return W * d[:, None] * d[None, :]


def _pow2(x: float) -> float:
    return 2.0 ** round(math.log2(x)) if x > 0 and math.isfinite(x) else 1.0


def _balance(A: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d`` with ``xi = d * xi_b``: the plant's states balanced, the held signal to the plant's scale."""
    n = A.shape[0]
    G = np.abs(A) + (np.abs(X) @ np.abs(X).T if X.size else 0.0)
    _, (dx, _) = scipy.linalg.matrix_balance(G, permute=False, separate=True)
    dx = np.asarray(dx, dtype=float)
    Ab = A / dx[:, None] * dx[None, :]
    Xb = X / dx[:, None]
    du = _pow2(float(np.linalg.norm(Ab, 2)) / float(np.linalg.norm(Xb, 2))) if np.any(Xb) else 1.0
    return np.concatenate([dx, np.full(X.shape[1], du)])[: n + X.shape[1]]


def _flow(A, X, T, E, F, n, T1=None) -> LoopFlow:
    d = _balance(A, X)
    N = np.block([[A, X], [np.zeros((X.shape[1], n + X.shape[1]))]])
    Nb = N / d[:, None] * d[None, :]
    T1b = None if T1 is None else T1 / d[:, None]
    return LoopFlow(Nb, T / d[:, None], E * d[None, :], F, n, T1b, d)


def loop_flow(loop: HeldLoop, purpose: str = "random holds") -> LoopFlow:
    """The flow of a loop without a reaction delay (module notes).

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    purpose : str
        For the error message of a loop that has none.

    Returns
    -------
    LoopFlow

    Raises
    ------
    InvalidValueError
        For a loop whose map is not one exponential (a :class:`~sampledata.StaggeredLoop`).
    """
    A = np.asarray(loop.A, dtype=float)
    n, nz = A.shape[0], loop.nstates
    try:
        B, L = loop.held_input(purpose)
    except MissingDataError:
        A1 = np.asarray(getattr(loop, "A1"), dtype=float)
        return _flow(A, A1, np.vstack([np.eye(n), np.eye(n)]), np.hstack([np.eye(n), np.zeros((n, n))]),
                     np.zeros((n, n)), n)
    B, L = np.asarray(B, dtype=float), np.asarray(L, dtype=float)
    m = B.shape[1]
    Ex = np.eye(n, nz)
    F = loop.closed_map(np.zeros((n, n)), np.zeros((n, m)))
    E = np.zeros((nz, n + m))
    E[:n, :n] = np.eye(n)
    flow = _flow(A, B, np.vstack([Ex, L]), E, F, n)
    h = loop.time_unit()
    ref = loop.lifted_matrix(h)
    if not np.allclose(flow.phi(h), ref, rtol=1e-8, atol=1e-10 * max(1.0, float(np.abs(ref).max()))):
        raise InvalidValueError(f"{purpose} needs a loop whose lifted map is one matrix exponential; "
                                f"{type(loop).__name__}'s is not")
    return flow


def delayed_flow(loop: HeldLoop, purpose: str = "random reaction delays") -> LoopFlow:
    """The flow of a static gain whose instructions act after a delay, on ``z = (x_k, u_{k-1})`` (module notes).

    Parameters
    ----------
    loop : SampledDataSystem
        Built from a plant and a gain.
    purpose : str

    Returns
    -------
    LoopFlow
    """
    if not isinstance(loop, SampledDataSystem):
        raise InvalidValueError(f"{purpose} need a static gain (a SampledDataSystem); got {type(loop).__name__}")
    B, K = loop.require_input_data(purpose)
    A = np.asarray(loop.A, dtype=float)
    n, m = B.shape
    E = np.zeros((n + m, n + m))
    E[:n, :n] = np.eye(n)
    F = np.zeros((n + m, n + m))
    F[n:, :n] = -K
    T1 = np.zeros((n + m, n + m))
    T1[n:, :n], T1[n:, n:] = -K, -np.eye(m)
    return _flow(A, B, np.eye(n + m), E, F, n, T1)
