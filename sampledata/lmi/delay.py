"""Holds with a reaction delay: two sound Lyapunov-Krasovskii certificates.

An instruction computed at ``t_k`` acts from ``t_k + Sigma`` until the next one
acts, so ``x' = A x + A1 x(t_k)`` on ``[t_k + Sigma, t_{k+1} + Sigma)``. The
paper proposes Prop. 2 with ``Delta`` replaced by ``Delta + Sigma``, unproven;
it is unsound: on the default OVM ring Prop. 2 certifies 1.09 s, which would
certify ``Delta = 0.09`` s at ``Sigma = 1.0`` s, yet that periodic hold has
lifted spectral radius 1.013. (Its functional does not vanish where the
control switches, so it may jump up.) With ``h = Delta + Sigma`` and
``rho = t - t_k - Sigma`` in ``[0, Delta)`` (time since the switch), two
functionals are used here, and a hold length counts as certified when either
one's LMIs hold:

**Sawtooth** (Prop. 2's functional restarted at the switches, plus a window
that sees the delay)::

    V = x^T P x + (Delta - rho) int_{t-rho}^t xdot^T U xdot + h int_{-h}^0 int_{t+theta}^t xdot^T R xdot.

The middle term vanishes at every switch, so V never jumps up. With
``nu = (x - x(t_k + Sigma)) / rho`` and ``w = x(t_k + Sigma) - x(t_k)``, Jensen's
inequality on ``[t - rho, t]`` and on ``[t_k, t_k + Sigma]`` (inside the window
of length ``h``) and the descriptor multipliers ``P2, P3`` on
``x' = (A + A1) x - rho A1 nu - A1 w`` give a matrix affine in ``rho``, so its
two ends suffice (``Acl = A + A1``, ``Phi11 = He(P2^T Acl)``,
``X = P - P2^T + Acl^T P3``, ``Z = -P3 - P3^T``; vectors ``(x, xdot, w)`` and
``(x, xdot, nu, w)``)::

    N0 = [[Phi11, X, -P2^T A1], [*, Z + Delta U + h^2 R, -P3^T A1], [*, *, -(h/Sigma) R]] < 0,
    N1 = [[Phi11, X, -Delta P2^T A1, -P2^T A1], [*, Z + h^2 R, -Delta P3^T A1, -P3^T A1],
          [*, *, -Delta (U + h R), 0], [*, *, 0, -(h/Sigma) R]] < 0,    P, U, R > 0.

At ``Sigma -> 0`` it is Prop. 2. The same matrices certify every hold up to
``Delta`` with any constant delay in ``[0, Sigma]`` (``Form.SAWTOOTH_DELAY``).
As in Prop. 2, ``U = Kt^T u Kt`` and ``R = Kt^T q Kt`` for ``A1 = -Bt Kt`` lose
nothing (only ``Kt nu`` and ``Kt w`` enter the dynamics), so the solve is ``(2n + 2r)``-dimensional.

**Interval delay** (Jensen with Park's reciprocally convex bound; e.g.
Fridman 2014, Introduction to Time-Delay Systems, Sec. 3.6): valid for any
age ``tau(t) = t - t_k`` of the acting instruction in ``[Sigma, h]``, however
it varies. For a constant reaction delay that is exactly Sigma
(``Form.INTERVAL_DELAY``): a longer constant delay ages the instruction past
``h``, a shorter one below Sigma, and neither is covered (a counterexample is
in the tests). Better than the sawtooth form for delays long against the
hold::

    V = x^T P x + int_{t-Sigma}^t x^T S0 x + int_{t-h}^{t-Sigma} x^T S1 x
        + Sigma int_{-Sigma}^0 int_{t+theta}^t xdot^T R0 xdot
        + Delta int_{-h}^{-Sigma} int_{t+theta}^t xdot^T R1 xdot,

with ``eta = col(x, xdot, x(t - Sigma), x(t - tau), x(t - h))``; the LMIs are
:func:`interval_lmis` (``Psi < 0``, ``[[R1, S12], [S12^T, R1]] >= 0``,
``P, S0, S1, R0, R1 > 0``).

:func:`delay_lmis` rebuilds either set from a certificate's matrices, which
tell the forms apart (``U`` and ``R``: sawtooth; ``S0`` ...: interval).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidValueError
from ..results import Certificate, Form, SolverStats, Status
from ..scaling import Normalisation, normalise
from ..system import SampledDataSystem
from ._factor import Factored, bmat, descriptor_blocks, factor
from .solve import neg_def, pos_def, solve_for_margin, verify
from .._blas import one_blas_thread

# Public; sawtooth_lmis, interval_lmis, delay_certificate and FORMS serve the package's own modules.
__all__ = ["delay_lmis"]

#: The delay forms in the order they are tried.
def _verify(norm: Normalisation[SampledDataSystem], cert: Certificate, mats, margin: float,
            budget: int) -> tuple[Status, float]:
    assert cert.form is not None
    checked = _verified(norm.system, norm.time(cert.delta), norm.time(cert.reaction_delay), dict(mats), None,
                        margin, cert.form)
    return checked.status, checked.margin


# Double integrals and int x^T S x carry one factor c more than Prop. 2's matrices.
SAWTOOTH_DELAY = Form.register(Form(
    "SAWTOOTH_DELAY",
    claim="sawtooth reaction-delay functional: stability for every sampling pattern with holds <= {delta} and any "
          "constant reaction delay in [0, {reaction_delay}]",
    rate_powers={"P": 0, "U": 0, "R": 1, "P2": 0, "P3": -1},
    applies_to="a static gain (SampledDataSystem) with a reaction delay",
    certificate="lk_certificate", search="lk_hold_limit", verify=_verify, normalise=normalise))
INTERVAL_DELAY = Form.register(Form(
    "INTERVAL_DELAY",
    claim="interval-delay functional: stability for every sampling pattern with holds <= {delta} and the constant "
          "reaction delay {reaction_delay} exactly (more generally any time-varying delay whose acting instruction is "
          "between {reaction_delay} and {reaction_delay} + {delta} old); it does not cover other constant delays",
    rate_powers={"P": 0, "S0": 1, "S1": 1, "R0": 1, "R1": 1, "S12": 1, "P2": 0, "P3": -1},
    applies_to="a static gain (SampledDataSystem) with a reaction delay, where the sawtooth form fails",
    certificate="lk_certificate", search="lk_hold_limit", verify=_verify, normalise=normalise))

FORMS = (SAWTOOTH_DELAY, INTERVAL_DELAY)


def sawtooth_lmis(A, A1, delta, sigma, P, U, R, P2, P3):
    """``(N0, N1)`` of the sawtooth functional, numpy or cvxpy; both must be negative definite."""
    h = delta + sigma
    Phi, X, Z = descriptor_blocks(A + A1, P, P2, P3)
    G1, G2 = -P2.T @ A1, -P3.T @ A1
    W = -(h / sigma) * R
    O = np.zeros(A.shape)
    N0 = bmat([[Phi, X, G1], [X.T, Z + delta * U + h**2 * R, G2], [G1.T, G2.T, W]])
    N1 = bmat([[Phi, X, delta * G1, G1], [X.T, Z + h**2 * R, delta * G2, G2],
                   [delta * G1.T, delta * G2.T, -delta * (U + h * R), O], [G1.T, G2.T, O, W]])
    return N0, N1


def interval_lmis(A, A1, sigma_squared, delta_squared, P, S0, S1, R0, R1, S12, P2, P3):
    """``Psi`` and Park's matrix of the interval-delay functional, numpy or cvxpy.

    The squares come in as such so that they can be cvxpy Parameters (DPP
    allows no product of parameters).
    """
    O = np.zeros(A.shape)
    P11 = P2.T @ A + A.T @ P2 + S0 - R0
    P12 = P - P2.T + A.T @ P3
    P14, P24 = P2.T @ A1, P3.T @ A1
    Psi = bmat([[P11, P12, R0, P14, O],
                [P12.T, -P3 - P3.T + sigma_squared * R0 + delta_squared * R1, O, P24, O],
                [R0.T, O, -S0 + S1 - R0 - R1, R1 - S12, S12],
                [P14.T, P24.T, (R1 - S12).T, -2 * R1 + S12 + S12.T, R1 - S12],
                [O, O, S12.T, (R1 - S12).T, -S1 - R1]])
    return Psi, bmat([[R1, S12], [S12.T, R1]])


@one_blas_thread
def delay_lmis(A, A1, delta, sigma, form: Form | None = None,
               **matrices) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """The matrices a delay certificate claims definite.

    Parameters
    ----------
    A, A1 : ndarray, shape (n, n)
        The loop.
    delta, sigma : float
        Hold bound and reaction delay of the certificate.
    form : Form, optional
        ``Form.SAWTOOTH_DELAY`` or ``Form.INTERVAL_DELAY`` (``Certificate.form``);
        by default told apart by the matrices' names (``U``: sawtooth).
    **matrices
        ``Certificate.matrices`` of a delay certificate.

    Returns
    -------
    negative, positive : list of ndarray
        Matrices that must be negative, and positive, definite.
    """
    if form is None:
        form = Form.SAWTOOTH_DELAY if "U" in matrices else Form.INTERVAL_DELAY
    m = matrices
    if form is Form.SAWTOOTH_DELAY:
        N0, N1 = sawtooth_lmis(A, A1, delta, sigma, m["P"], m["U"], m["R"], m["P2"], m["P3"])
        return [N0, N1], [m["P"], m["U"], m["R"]]
    if form is not Form.INTERVAL_DELAY:
        raise InvalidValueError(f"form must be a delay form; got {form!r}")
    Psi, park = interval_lmis(A, A1, sigma**2, delta**2, **m)
    return [Psi], [park, m["P"], m["S0"], m["S1"], m["R0"], m["R1"]]


def _sawtooth_reduced(f: Factored, p: dict, P, P2, P3, u, q):
    """Reduced ``(N0, N1)`` on ``(x, xdot, Kt w)`` and ``(x, xdot, Kt nu, Kt w)``; `p` holds
    ``delta, h2 = h**2, hs = h / sigma, dh = delta * h`` (numbers or Parameters)."""
    Phi, X, Z = descriptor_blocks(f.A + f.A1, P, P2, P3)
    G1, G2 = P2.T @ f.Bt, P3.T @ f.Bt
    Kt, O = f.Kt, np.zeros((f.r, f.r))
    N0 = bmat([[Phi, X, G1], [X.T, Z + Kt.T @ (p["delta"] * u + p["h2"] * q) @ Kt, G2], [G1.T, G2.T, -p["hs"] * q]])
    N1 = bmat([[Phi, X, p["delta"] * G1, G1], [X.T, Z + Kt.T @ (p["h2"] * q) @ Kt, p["delta"] * G2, G2],
               [p["delta"] * G1.T, p["delta"] * G2.T, -p["delta"] * u - p["dh"] * q, O],
               [G1.T, G2.T, O, -p["hs"] * q]])
    return N0, N1


def _sawtooth_values(delta: float, sigma: float) -> dict:
    h = delta + sigma
    return {"delta": delta, "h2": h * h, "hs": h / sigma, "dh": delta * h}


@dataclass(frozen=True)
class _MarginProblem:
    """A margin-maximising problem (DPP) with its parameters and the variables it returns."""

    problem: cp.Problem
    params: dict[str, cp.Parameter]
    t: cp.Variable
    variables: dict[str, cp.Variable]


@functools.lru_cache(maxsize=16)
def _sawtooth_problem(sys: SampledDataSystem) -> _MarginProblem:
    """Margin-maximising reduced problem; ``P, u, q <= I`` bound the homogeneous LMIs."""
    f = factor(sys)
    n, r = f.n, f.r
    v = {"P": cp.Variable((n, n), symmetric=True, name="P"), "P2": cp.Variable((n, n), name="P2"),
         "P3": cp.Variable((n, n), name="P3"), "u": cp.Variable((r, r), symmetric=True, name="u"),
         "q": cp.Variable((r, r), symmetric=True, name="q")}
    params = {k: cp.Parameter(nonneg=True, name=k) for k in ("delta", "h2", "hs", "dh")}
    t = cp.Variable()
    N0, N1 = _sawtooth_reduced(f, params, v["P"], v["P2"], v["P3"], v["u"], v["q"])
    cons = [neg_def(N0, t), neg_def(N1, t)] + [pos_def(v[k], t) for k in ("P", "u", "q")]
    cons += [v["P"] << np.eye(n), v["u"] << np.eye(r), v["q"] << np.eye(r)]
    return _MarginProblem(cp.Problem(cp.Maximize(t), cons), params, t, v)


_INTERVAL_SYMMETRIC = ("P", "S0", "S1", "R0", "R1")


@functools.lru_cache(maxsize=16)
def _interval_problem(sys: SampledDataSystem) -> _MarginProblem:
    """Margin-maximising interval-delay problem at ``sigma**2, Delta**2``."""
    n = sys.nstates
    v = {k: cp.Variable((n, n), symmetric=True, name=k) for k in _INTERVAL_SYMMETRIC}
    v.update({k: cp.Variable((n, n), name=k) for k in ("S12", "P2", "P3")})
    params = {"s2": cp.Parameter(nonneg=True), "d2": cp.Parameter(nonneg=True)}
    t = cp.Variable()
    Psi, park = interval_lmis(sys.A, sys.A1, params["s2"], params["d2"], **v)
    cons = [neg_def(Psi, t), pos_def(park, t)] + [pos_def(v[k], t) for k in _INTERVAL_SYMMETRIC]
    cons += [v[k] << np.eye(n) for k in _INTERVAL_SYMMETRIC]
    return _MarginProblem(cp.Problem(cp.Maximize(t), cons), params, t, v)


def delay_certificate(sys: SampledDataSystem, delta: float, sigma: float, solver: str, margin: float,
                      forms: tuple[Form, ...] = FORMS) -> Certificate:
    """The first certified of `forms` for holds ``<= delta`` with delay `sigma` > 0, else the last attempt.

    No normalisation here: :func:`sampledata.lk_certificate` passes the normalised loop.
    """
    for form in forms:
        cert = _form_certificate(sys, delta, sigma, solver, margin, form)
        if cert.certified:
            break
    return cert


def _form_certificate(sys, delta, sigma, solver, margin, form: Form) -> Certificate:
    if form is Form.SAWTOOTH_DELAY:
        mp = _sawtooth_problem(sys)
        values = _sawtooth_values(delta, sigma)
    else:
        mp = _interval_problem(sys)
        values = {"s2": sigma**2, "d2": delta**2}
    for k, val in values.items():
        mp.params[k].value = val
    failure, stats, t_opt = solve_for_margin(mp.problem, mp.t, solver)
    if failure is not None:
        return Certificate(failure, delta, t_opt, stats=stats, form=form, reaction_delay=sigma)
    values = {k: var.value for k, var in mp.variables.items()}
    if any(v is None for v in values.values()):
        return Certificate(Status.SOLVER_FAILED, delta, t_opt, stats=stats, form=form, reaction_delay=sigma)
    found = {k: np.asarray(v, dtype=float) for k, v in values.items()}
    if form is Form.SAWTOOTH_DELAY:
        return _sawtooth_verified(sys, delta, sigma, found, stats, margin)
    return _verified(sys, delta, sigma, found, stats, margin, form)


def _sawtooth_verified(sys, delta, sigma, red: dict, stats, margin) -> Certificate:
    """Full-size matrices from the reduced ones: ``U = Kt^T u Kt + eps I`` (likewise R)."""
    f = factor(sys)
    N0, N1 = _sawtooth_reduced(f, _sawtooth_values(delta, sigma), red["P"], red["P2"], red["P3"], red["u"], red["q"])
    _, t_red = verify([N0, N1], [red["P"], red["u"], red["q"]], 0.0)
    if not t_red > 0:
        return Certificate(Status.NOT_VERIFIED, delta, t_red, {}, stats, form=Form.SAWTOOTH_DELAY,
                           reaction_delay=sigma)
    h = delta + sigma
    # eps I adds (delta + h^2) eps to the xdot block: keep that below half the margin.
    eps = t_red / (2 * (delta + h * h))
    mats = {"P": red["P"], "U": f.expand(red["u"], eps), "R": f.expand(red["q"], eps), "P2": red["P2"],
            "P3": red["P3"]}
    return _verified(sys, delta, sigma, mats, stats, margin, Form.SAWTOOTH_DELAY)


def _verified(sys, delta, sigma, mats: dict[str, NDArray[np.float64]], stats: SolverStats | None, margin,
              form: Form) -> Certificate:
    scale = max(np.linalg.norm(m, 2) for m in mats.values())
    mats = {k: m / scale for k, m in mats.items()}
    status, got = verify(*delay_lmis(sys.A, sys.A1, delta, sigma, form, **mats), margin)
    return Certificate(status, delta, got, mats, stats, form=form, reaction_delay=sigma)
