"""Props. 1, 3 and 5 of Li, Dong, Wu: Lyapunov bounds on the hold length.

These bounds hold "up to scaling constants" (c', c''): with the defaults of 1
they indicate trends (the paper's Figs. 4, 5, 8), they certify nothing.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from .validation import as_matrix, as_positive, sym
from .errors import InvalidValueError, UnstableLoopError
from .exact import continuous_abscissa
from .results import LyapunovBound, LyapunovForm, UltimateBound
from .system import SampledDataSystem
from ._blas import one_blas_thread

__all__ = ["lyapunov_hold_bound", "lyapunov_matrix", "lyapunov_ultimate_bound"]

_FORMS = tuple(f.value for f in LyapunovForm)


@one_blas_thread
def lyapunov_matrix(sys: SampledDataSystem, Q: ArrayLike | None = None, *, form: str = "paper"):
    """Solve the Lyapunov equation of the continuous closed loop ``Acl = A + A1``.

    ``form="paper"`` solves ``Acl P + P Acl^T = -Q`` as the paper writes it;
    ``form="transposed"`` solves ``Acl^T P + P Acl = -Q``, the equation that
    makes ``V = x^T P x`` decrease along ``x' = Acl x``. The two coincide when
    ``Acl`` is normal.

    Parameters
    ----------
    sys : SampledDataSystem
    Q : array_like, shape (nstates, nstates), optional
        Symmetric positive definite right-hand side; the identity by default.
    form : {"paper", "transposed"}, optional

    Returns
    -------
    P, Q : ndarray, shape (nstates, nstates)

    Raises
    ------
    UnstableLoopError
        If ``A + A1`` is not Hurwitz (no positive definite solution exists).
    """
    if form not in _FORMS:
        raise InvalidValueError(f"form must be one of {_FORMS}; got {form!r}")
    n = sys.nstates
    Qm = np.eye(n) if Q is None else as_matrix(Q, "Q", rows=n, cols=n, context="(nstates, nstates)")
    if Q is not None and (not np.allclose(Qm, Qm.T) or np.linalg.eigvalsh(sym(Qm)).min() <= 0):
        raise InvalidValueError("Q must be symmetric positive definite")
    alpha = continuous_abscissa(sys)
    if alpha >= 0:
        raise UnstableLoopError(
            f"the continuous closed loop A + A1 is not Hurwitz (max Re eig = {alpha:.3g}); "
            "Prop. 1 needs a Lyapunov function of the continuous loop"
        )
    Acl = sys.closed_loop_matrix
    P = sym(scipy.linalg.solve_continuous_lyapunov(Acl if form == "paper" else Acl.T, -Qm))
    return P, Qm


@one_blas_thread
def lyapunov_hold_bound(
    sys: SampledDataSystem,
    *,
    Q: ArrayLike | None = None,
    c_prime: float = 1.0,
    form: str = "paper",
    d_v: float = 0.0,
    Bd: ArrayLike | None = None,
    reaction_delay: float = 0.0,
    D_v: float = 1.0,
    c_second: float = 1.0,
) -> LyapunovBound:
    """Prop. 1 (and Props. 3, 5): a hold length below which ``V = x^T P x`` still decreases.

    ``delta = c' sigma_min(Q) / (sigma_max(P) (sigma_max(A) + sigma_max(A1))**2)``
    with ``P`` from :func:`lyapunov_matrix`. With a vanishing magnitude error
    ``||d|| <= d_v ||x||`` entering as ``Bd d`` (Prop. 3) the numerator loses
    ``5 sigma_max(Bd P + P Bd^T) d_v``; with a reaction delay up to
    ``reaction_delay`` (Prop. 5) the bound loses ``c'' D_v Sigma``. Each
    proposition alone is the paper's; asking for both subtracts both
    penalties, as the two proofs' perturbation terms add. Negative values
    are clipped to 0 (no hold length).

    Parameters
    ----------
    sys : SampledDataSystem
    Q : array_like, optional
        Positive definite right-hand side; the identity by default.
    c_prime : float, optional
        The propositions' constant ``c' > 0``.
    form : {"paper", "transposed"}, optional
        Which Lyapunov equation to solve; see :func:`lyapunov_matrix`.
    d_v : float, optional
        Vanishing magnitude error bound (Prop. 3), >= 0.
    Bd : array_like, shape (nstates, nstates), optional
        How the error enters; the identity by default.
    reaction_delay : float, optional
        Upper bound Sigma of the reaction delay (Prop. 5), >= 0.
    D_v : float, optional
        Prop. 5's smoothness constant ``D_v >= 0``.
    c_second : float, optional
        Prop. 5's constant ``c'' > 0``.

    Returns
    -------
    LyapunovBound
        The bound and its parts (the paper's Fig. 5 plots them).
    """
    c_prime = as_positive(c_prime, "c_prime")
    d_v = as_positive(d_v, "d_v", allow_zero=True)
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    D_v = as_positive(D_v, "D_v", allow_zero=True)
    c_second = as_positive(c_second, "c_second")
    P, Qm = lyapunov_matrix(sys, Q, form=form)
    s_min_q = float(np.linalg.svd(Qm, compute_uv=False).min())
    s_max_p = float(np.linalg.norm(P, 2))
    s_max_a = float(np.linalg.norm(sys.A, 2))
    s_max_a1 = float(np.linalg.norm(sys.A1, 2))
    s_bdp = _sigma_bdp(P, Bd, sys.nstates) if (d_v > 0 or Bd is not None) else float("nan")
    numerator = s_min_q - (5 * s_bdp * d_v if d_v > 0 else 0.0)
    delta = c_prime * numerator / (s_max_p * (s_max_a + s_max_a1) ** 2) - c_second * D_v * sigma
    return LyapunovBound(max(delta, 0.0), s_min_q, s_max_p, s_max_a, s_max_a1, c_prime, LyapunovForm(form), P, Qm,
                         s_bdp, d_v, sigma, D_v, c_second if sigma > 0 else 0.0)


@one_blas_thread
def lyapunov_ultimate_bound(
    sys: SampledDataSystem,
    d_nv: float,
    *,
    Bd: ArrayLike | None = None,
    d: float = 2.0,
    Q: ArrayLike | None = None,
    c_prime: float = 1.0,
    form: str = "paper",
) -> UltimateBound:
    """Prop. 3, non-vanishing error ``||d(t)|| <= d_nv``: the ultimate bound on ``||x||``.

    ``||x|| <= 10 sigma_max(Bd P + P Bd^T) d_nv / (sigma_min(Q) / d)`` for
    holds up to Prop. 1's bound (returned as ``hold_bound``).

    Parameters
    ----------
    sys : SampledDataSystem
    d_nv : float
        Error size, >= 0.
    Bd : array_like, shape (nstates, nstates), optional
        How the error enters (identity by default; the traffic layer passes
        ``diag(0, 1, ..., 0, 1)``).
    d : float, optional
        The proof's decrease factor, > 1.
    Q, c_prime, form
        As in :func:`lyapunov_hold_bound`.

    Returns
    -------
    UltimateBound
        The bound, with Prop. 1's hold bound it holds under.
    """
    d_nv = as_positive(d_nv, "d_nv", allow_zero=True)
    d = as_positive(d, "d")
    if d <= 1:
        raise InvalidValueError(f"d must be > 1; got {d}")
    base = lyapunov_hold_bound(sys, Q=Q, c_prime=c_prime, form=form, Bd=Bd)
    # Prop. 1's bound leaves sigma_max(Bd P + P Bd^T) undefined when no error enters it.
    s_bdp = _sigma_bdp(base.P, Bd, sys.nstates)
    bound = 10 * d * s_bdp * d_nv / base.sigma_min_Q
    return UltimateBound(bound, d_nv, d, s_bdp, base)


def _sigma_bdp(P, Bd, n) -> float:
    Bdm = np.eye(n) if Bd is None else as_matrix(Bd, "Bd", rows=n, cols=n, context="(nstates, nstates)")
    return float(np.linalg.norm(Bdm @ P + P @ Bdm.T, 2))
