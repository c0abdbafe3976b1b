"""The lifted decrease of a static-gain loop as an interval family (notes in :mod:`sampledata.lmi.lifted`).

``F(h) = (Phi(h)^T P Phi(h) - P) / h`` with ``Phi(h) = I + h G(h) Acl``: its
value and derivative, its curvature bounds and its held-flow model, shared by
the lifted certificate, the lifted synthesis, the guaranteed cost, the decay
rate, the robust certificate and the safe sets.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..system import SampledDataSystem
from ._interval import EXP_MAX, Family, Term, log_norm
from ._taylor import HeldFlow

__all__ = ["StaticFamily", "decrease", "held_integrals", "MODAL_KAPPA_MAX"]

def held_integrals(A: NDArray[np.float64], h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G(h) = int_0^1 e^{A h u} du`` and ``G'(h) = A int_0^1 u e^{A h u} du``."""
    n = A.shape[0]
    I, Z = np.eye(n), np.zeros((n, n))
    E = scipy.linalg.expm(np.block([[A * h, I, Z], [Z, Z, I], [Z, Z, Z]]))
    G, H = E[:n, n:2 * n], E[:n, 2 * n:]  # H = int_0^1 (1 - u) e^{A h u} du
    return G, A @ (G - H)


def decrease(Acl, G, P, h):
    """``F(h)`` from ``G = G(h)``; `P` may be a cvxpy expression."""
    X = P @ (G @ Acl)
    return X + X.T + h * ((G @ Acl).T @ P @ (G @ Acl))


def _derivative(Acl, G, G1, P, h):
    X = P @ (G1 @ Acl)
    Y = (G1 @ Acl).T @ P @ (G @ Acl)
    return X + X.T + (G @ Acl).T @ P @ (G @ Acl) + h * (Y + Y.T)


class _Curvature:
    """``sup ||F''||`` on ``[a, b]`` for ``P = I``, in given coordinates (module notes).

    ``||F''|| <= 2 c g2 + 4 c^2 g0 g1 + h c^2 (2 g0 g2 + 2 g1^2)`` with
    ``c = ||Acl||`` and ``g_k`` bounds of ``||G^(k)||``; of two bounds of each
    ``g_k`` the smaller is taken: ``||A||^k e^{mu h} / (k + 1)``, and the
    modal ``kappa(V) max_i |lambda_i|^k int_0^1 u^k e^{Re(lambda_i) h u} du``
    (``A = V diag(lambda) V^-1``), which does not grow with a fast stable mode.
    """

    def __init__(self, A: NDArray[np.float64], Acl: NDArray[np.float64]):
        # Python floats: a bound too large for a float is inf, silently and soundly.
        self.nA = float(np.linalg.norm(A, 2))
        self.c = float(np.linalg.norm(Acl, 2))
        self.mu = log_norm(A)
        lam, V = np.linalg.eig(A)
        kappa = float(np.linalg.cond(V))
        # an eigenbasis too ill-conditioned to trust (a defective A) leaves the norm bound alone
        self.modal = (lam, kappa) if math.isfinite(kappa) and kappa < MODAL_KAPPA_MAX and np.allclose(
            (V * lam) @ np.linalg.inv(V), A, rtol=0, atol=1e-12 * max(self.nA, 1.0)) else None

    def norm_bounds(self, b: float) -> tuple[float, float, float]:
        """``g_0, g_1, g_2`` from ``||A||`` and the log-norm on ``[0, b]`` (inf where ``e^{mu b}`` overflows)."""
        if self.mu * b > EXP_MAX:
            return math.inf, math.inf, math.inf
        E = math.exp(self.mu * b)
        return E, self.nA * E / 2, self.nA**2 * E / 3

    def modal_bounds(self, a: float, b: float) -> tuple[float, float, float]:
        """``g_0, g_1, g_2`` on ``[a, b]`` from the eigenvalues (inf without a trusted eigenbasis)."""
        if self.modal is None:
            return math.inf, math.inf, math.inf
        lam, kappa = self.modal
        # each integral decreases in h for a stable mode and increases for an unstable one
        s = lam.real * np.where(lam.real <= 0, a, b)
        g = kappa * np.max(np.abs(lam)[None, :] ** _K * _moments(s), axis=1)
        return float(g[0]), float(g[1]), float(g[2])

    def norm(self, a: float, b: float) -> float:
        """The bound from ``||A||`` and the log-norm alone."""
        return self._combine(b, self.norm_bounds(b))

    def best(self, a: float, b: float) -> float:
        """The bound from the smaller of the two bounds of each ``g_k``."""
        return self._combine(b, tuple(min(x, y) for x, y in zip(self.norm_bounds(b), self.modal_bounds(a, b))))

    def _combine(self, b: float, g: tuple[float, ...]) -> float:
        g0, g1, g2 = g
        if not math.isfinite(g0 + g1 + g2):
            return math.inf
        c = self.c
        return 2 * c * g2 + 4 * c * c * g0 * g1 + b * c * c * (2 * g0 * g2 + 2 * g1 * g1)


#: Above this condition number of the eigenvectors the modal bound is not used.
MODAL_KAPPA_MAX = 1e8


_K = np.arange(3.0)[:, None]
_FACTORIAL = np.array([[1.0], [1.0], [2.0]])


def _moments(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Upper bounds of ``int_0^1 u^k e^{s u} du`` for k = 0, 1, 2 (rows) and each ``s``.

    ``e^{max(s, 0)} / (k + 1)``, and for ``s < 0`` also ``k! / |s|^(k+1)``
    (the integral to infinity). For ``s <= 0`` they exceed the integral by at
    most 1.6, 2.4 and 3.6 times for k = 0, 1, 2 (near ``|s| = k + 1``).
    """
    out = np.exp(np.minimum(np.maximum(s, 0.0), EXP_MAX))[None, :] / (_K + 1)
    out[:, s > EXP_MAX] = math.inf
    with np.errstate(divide="ignore"):
        tail = _FACTORIAL / np.where(s < 0, -s, 0.0)[None, :] ** (_K + 1)
    return np.minimum(out, tail)


def _scaled(scale: float, bound: Callable[[float, float], float], a: float, b: float) -> float:
    return scale * bound(a, b)


@dataclass(frozen=True, eq=False)
class StaticFamily(Family):
    """``F(h) = (Phi(h)^T P Phi(h) - P) / h`` on ``[0, delta]`` for a static gain (module notes)."""

    A: NDArray[np.float64]
    Acl: NDArray[np.float64]
    G: Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]]

    @property
    def nstates(self) -> int:  # type: ignore[override]
        return self.A.shape[0]

    @classmethod
    def of(cls, sys: SampledDataSystem) -> "StaticFamily":
        A = sys.A
        return cls(A, sys.closed_loop_matrix, functools.partial(held_integrals, A))

    def terms(self, h: float) -> list[Term]:
        # F(h) = M^T P N + N^T P M with M = G(h) Acl and N = I + h M / 2
        M = self.G(h)[0] @ self.Acl
        return [(M, np.eye(self.nstates) + h / 2 * M, 2.0)]

    def value(self, h: float, P: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        G, G1 = self.G(h)
        return decrease(self.Acl, G, P, h), _derivative(self.Acl, G, G1, P, h)

    @functools.cached_property
    def _curvature(self) -> _Curvature:
        return _Curvature(self.A, self.Acl)

    def curvature(self, P: NDArray[np.float64]) -> list[Callable[[float, float], float]]:
        # F_P = T F_I T in the coordinates y = T x, T = P^(1/2): ||F_P''|| <= ||P|| sup ||F_I''|| there (P-relative)
        w, Q = np.linalg.eigh(P)
        scale = float(w[-1])
        if not scale > 0:
            return []
        here = self._curvature
        bounds = [here.norm, here.best]
        if w[0] > 0:
            T, Ti = (Q * np.sqrt(w)) @ Q.T, (Q / np.sqrt(w)) @ Q.T
            bounds.append(_Curvature(T @ self.A @ Ti, T @ self.Acl @ Ti).best)
        return [functools.partial(_scaled, scale, bound) for bound in bounds]

    @functools.cached_property
    def _flow(self) -> HeldFlow:
        # x' = A x + A1 x_k: the held flow of (x, x_k), M = [[A, A1], [0, 0]], T = [I; I]
        n = self.nstates
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n], M[:n, n:] = self.A, self.Acl - self.A
        return HeldFlow(M, np.vstack([np.eye(n), np.eye(n)]))

    def models(self, P: NDArray[np.float64]) -> list[Callable[[float, float], float]]:
        return [self._flow.bound(P)]

    def cached(self) -> "StaticFamily":
        return dataclasses.replace(self, G=functools.lru_cache(maxsize=None)(self.G))
