"""Prop. 1 of Li, Dong, Wu: a Lyapunov bound on the hold length."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ._validation import as_matrix, as_positive, sym
from .errors import InvalidValueError, UnstableLoopError
from .exact import continuous_abscissa
from .results import LyapunovBound
from .system import SampledDataSystem

__all__ = ["lyapunov_hold_bound", "lyapunov_matrix"]

_FORMS = ("paper", "transposed")


def lyapunov_matrix(sys: SampledDataSystem, Q: ArrayLike | None = None, *, form: str = "paper"):
    """Solve the Lyapunov equation of the continuous closed loop ``Acl = A + A1``.

    ``form="paper"`` solves ``Acl P + P Acl^T = -Q`` as the paper writes it;
    ``form="transposed"`` solves ``Acl^T P + P Acl = -Q``, the equation that
    makes ``V = x^T P x`` decrease along ``x' = Acl x``. The two coincide when
    ``Acl`` is normal.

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


def lyapunov_hold_bound(
    sys: SampledDataSystem,
    *,
    Q: ArrayLike | None = None,
    c_prime: float = 1.0,
    form: str = "paper",
) -> LyapunovBound:
    """Prop. 1: a hold length below which the Lyapunov function still decreases.

    ``delta = c' sigma_min(Q) / (sigma_max(P) (sigma_max(A) + sigma_max(A1))**2)``
    with ``P`` from :func:`lyapunov_matrix`. The bound holds "up to a scaling
    constant c'": with the default ``c' = 1`` (as in the paper's experiments)
    it is a trend indicator, not a certificate.

    Parameters
    ----------
    sys : SampledDataSystem
    Q : array_like, optional
        Positive definite right-hand side; the identity by default.
    c_prime : float, optional
        The proposition's constant ``c' > 0``.
    form : {"paper", "transposed"}, optional
        Which Lyapunov equation to solve; see :func:`lyapunov_matrix`.

    Returns
    -------
    LyapunovBound
        The bound and its parts (the paper's Fig. 5 plots them).
    """
    c_prime = as_positive(c_prime, "c_prime")
    P, Qm = lyapunov_matrix(sys, Q, form=form)
    s_min_q = float(np.linalg.svd(Qm, compute_uv=False).min())
    s_max_p = float(np.linalg.norm(P, 2))
    s_max_a = float(np.linalg.norm(sys.A, 2))
    s_max_a1 = float(np.linalg.norm(sys.A1, 2))
    delta = c_prime * s_min_q / (s_max_p * (s_max_a + s_max_a1) ** 2)
    return LyapunovBound(delta, s_min_q, s_max_p, s_max_a, s_max_a1, c_prime, form, P, Qm)
