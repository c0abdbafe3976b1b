"""Safe and stable: a level set of a lifted certificate that held trajectories never leave, inside a polytope.

If ``P`` is a lifted certificate on ``(0, delta]`` (:func:`sampledata.lifted_certificate`),
``Phi(tau)^T P Phi(tau) <= P`` for every ``tau`` in ``[0, delta]``, the
interval check having verified it on the whole interval. Between updates
``x(t_k + tau) = Phi(tau) x_k`` with ``tau <= h_k <= delta``, so
``V(x) = x^T P x`` never exceeds its value at the last update, and the set
``E_c = {x^T P x <= c}`` is invariant at every time, intersample included, for
every pattern of holds in ``(0, delta]``. A trajectory from ``E_c`` therefore
stays in the polytope ``{H x <= b}`` exactly when ``E_c`` lies in it,

    c h_i^T P^{-1} h_i <= b_i^2   for every row i,

and a held input bound ``|k_j^T x_k| <= u_j`` exactly when ``c k_j^T P^{-1} k_j <= u_j^2``:
:func:`safe_level` gives the largest such ``c`` of a certificate, tight for
its ``P`` (a state of ``E_c`` on a face is on it at time 0).

:func:`largest_safe_set` chooses ``P`` to make ``E_c`` large: in
``Q = P^{-1}`` (level 1) the lifted decrease of the synthesis,
``Phi(h) Q Phi(h)^T <= (1 - gamma h) Q`` (:mod:`sampledata.lmi.lifted_synthesis`,
with ``Y = K Q`` fixed by the gain), the containment ``h_i^T Q h_i <= b_i^2``
and ``k_j^T Q k_j <= u_j^2`` are all linear in ``Q``; it maximises ``t`` with
``Q >= t W`` for a shape ``W`` (the identity: the largest ball; ``d d^T`` plus
a small multiple of the identity: the longest segment along ``d``). The
proposal ``P = Q^{-1}`` is then certified by the lifted interval check and
its level recomputed as above: the SDP only proposes.

An output that moves between updates, ``y = g^T x(t) + e^T u_k``, reaches
``sqrt(c f(tau))`` a time ``tau`` after an update, ``f(tau) = r^T P^{-1} r`` with
``r(tau) = Phi(tau)^T g - K^T e``: its level ``y_max^2 / max f`` needs the
maximum over ``[0, delta]``, proved by the Taylor models of
:class:`~sampledata.lmi._taylor.HeldSpread` to the factor ``1 + tol``.

What it covers: the linear held loop ``x' = A x - B K x_k``, without
disturbance or reaction delay, every pattern of holds in ``(0, delta]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError, InvalidValueError
from .lmi._interval import interval_check
from .lmi._taylor import HeldSpread
from .lmi.dense import Block, Stacked
from .lmi.lifted import _G, lifted_certificate
from .lmi.solve import choose_solver, solve_blocks
from .results import Certificate, SolverStats, Status, Summarised
from .scaling import normalise
from .system import SampledDataSystem
from .validation import as_count, as_matrix, as_positive, as_real_array, sym

__all__ = ["SafeSet", "safe_level", "largest_safe_set"]

#: Relative shave of every level against the rounding of ``h^T P^{-1} h`` (far above it, far below any tolerance).
ROUNDING = 1e-10

#: Decrease rate ``gamma`` of the SDP, in the normalised time unit (room for the interval check's margin).
DECREASE = 1e-3


@dataclass(frozen=True, repr=False)
class SafeSet(Summarised):
    """A level set ``{x : x^T P x <= level}`` whose held trajectories stay in ``{H x <= b}``.

    Attributes
    ----------
    status : Status
        ``CERTIFIED`` when the lifted certificate of ``P`` holds on ``(0, delta]``; else the level is 0.
    level : float
        The largest ``c``: every trajectory of the linear held loop from
        ``x^T P x <= c`` satisfies ``H x(t) <= b`` (and the input bounds) at
        every time, for every hold pattern in ``(0, delta]``.
    delta : float
    P : ndarray, shape (nstates, nstates), or None
        The certificate's matrix (user coordinates).
    H : ndarray, shape (nrows, nstates)
    b : ndarray, shape (nrows,)
    row_levels : ndarray
        ``b_i^2 / h_i^T P^{-1} h_i`` for each row, then each bounded input's ``u_j^2 / k_j^T P^{-1} k_j``.
    certificate : Certificate
        The lifted certificate whose ``P`` it is.
    stats : SolverStats or None
        The SDP that proposed ``P`` (:func:`largest_safe_set`).
    """

    status: Status
    level: float
    delta: float
    P: NDArray[np.float64] | None
    H: NDArray[np.float64]
    b: NDArray[np.float64]
    row_levels: NDArray[np.float64]
    certificate: Certificate = field(compare=False)
    stats: SolverStats | None = field(default=None, compare=False)

    @property
    def certified(self) -> bool:
        return self.status.certified

    @property
    def binding(self) -> int:
        """The row (an input's after the rows of ``H``) that sets the level; -1 when not certified."""
        return int(np.argmin(self.row_levels)) if self.certified else -1

    @property
    def radius(self) -> float:
        """The largest ``r`` with the ball ``|x| <= r`` inside the set (0 when not certified)."""
        if not self.certified or self.P is None:
            return 0.0
        return math.sqrt(self.level / float(np.linalg.eigvalsh(self.P)[-1]))

    def scale(self, direction: ArrayLike) -> float:
        """The largest ``s`` with ``s * direction`` in the set.

        Parameters
        ----------
        direction : array_like, shape (nstates,)
            Nonzero.

        Returns
        -------
        float
            0 when not certified.
        """
        d = _direction(direction, self.H.shape[1])
        if not self.certified or self.P is None:
            return 0.0
        return math.sqrt(self.level / float(d @ self.P @ d))

    def contains(self, x: ArrayLike) -> bool:
        """Whether a state is in the set.

        Parameters
        ----------
        x : array_like, shape (nstates,)

        Returns
        -------
        bool
        """
        v = as_real_array(x, "x").ravel()
        if v.size != self.H.shape[1]:
            raise DimensionError(f"x has {v.size} entries; expected {self.H.shape[1]} (nstates)")
        return bool(self.certified and self.P is not None and v @ self.P @ v <= self.level)

    def summary(self) -> str:
        """The level, its binding row and what it covers.

        Returns
        -------
        str
        """
        head = f"SafeSet for every hold pattern up to {self.delta:g}"
        if not self.certified:
            return f"{head}: {self.status.message}"
        return (f"{head}: x'Px <= {self.level:.6g} (largest ball: radius {self.radius:.4g}), "
                f"row {self.binding} binding\n"
                f"  claim: from the set, H x(t) <= b (and the input and output bounds) at every time, intersample "
                f"included, for the linear held loop, every sequence of holds in (0, {self.delta:g}], no disturbance")


def _direction(direction: ArrayLike, n: int) -> NDArray[np.float64]:
    d = as_real_array(direction, "direction").ravel()
    if d.size != n:
        raise DimensionError(f"direction has {d.size} entries; expected {n} (nstates)")
    if not np.any(d):
        raise InvalidValueError("direction must be nonzero")
    return d


@dataclass(frozen=True)
class _Rows:
    """The safe set's rows: ``H x <= b``, held inputs ``|K_j x_k| <= u_j``, outputs ``C x(t) + D u(t) <= y``."""

    H: NDArray[np.float64]
    b: NDArray[np.float64]
    K: NDArray[np.float64]
    u: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    y: NDArray[np.float64]

    @property
    def closed(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The rows of ``x_k`` alone and their bounds (the level set's own extent decides them)."""
        return np.vstack([self.H, self.K]), np.r_[self.b, self.u]


def _polytope(sys: SampledDataSystem, H: ArrayLike, b: ArrayLike, input_bounds: ArrayLike | None,
              output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None) -> _Rows:
    """The validated rows of a safe set."""
    if not isinstance(sys, SampledDataSystem):
        raise InvalidValueError(f"sys must be a SampledDataSystem (a plant and a static gain); got "
                                f"{type(sys).__name__}")
    Bm, K = sys.require_input_data("a safe set")
    n, m = Bm.shape
    Hm = as_matrix(H, "H", cols=n, context="(nrows, nstates)")
    bv = _offsets(b, "b", Hm.shape[0], "H")
    if np.any(~np.any(Hm != 0, axis=1)):
        raise InvalidValueError("every row of H must be nonzero")
    u = np.full(m, math.inf) if input_bounds is None else as_real_array(input_bounds, "input_bounds").ravel()
    if u.size != m or np.any(~(u > 0)):
        raise InvalidValueError(f"input_bounds must hold {m} numbers > 0 (inf: unbounded); got {u}")
    bounded = np.isfinite(u)
    if output_bounds is None:
        C, D, y = np.zeros((0, n)), np.zeros((0, m)), np.zeros(0)
    else:
        if len(output_bounds) != 3:
            raise InvalidValueError("output_bounds must be a triple (C, D, y): C x(t) + D u(t) <= y")
        C = as_matrix(output_bounds[0], "output_bounds C", cols=n, context="(noutputs, nstates)")
        D = as_matrix(output_bounds[1], "output_bounds D", rows=C.shape[0], cols=m,
                      context="(noutputs, ninputs) to match C")
        y = _offsets(output_bounds[2], "output_bounds y", C.shape[0], "C")
    return _Rows(Hm, bv, K[bounded], u[bounded], C, D, y)


def _offsets(b: ArrayLike, name: str, rows: int, of: str) -> NDArray[np.float64]:
    bv = as_real_array(b, name).ravel()
    if bv.size != rows:
        raise DimensionError(f"{name} has {bv.size} entries; expected {rows} to match the rows of {of}")
    if np.any(~(bv > 0)):
        raise InvalidValueError(f"every entry of {name} must be > 0 (the origin strictly inside the safe set)")
    return bv


def _peak(spread: HeldSpread, i: int, end: float, tol: float, budget: int, samples: int = 64,
          rounds: int = 4) -> tuple[float, bool]:
    """``(top, proved)``: ``f_i <= (1 + tol) top`` on ``[0, end]``, proved by halving intervals."""
    grid = np.linspace(0.0, end, samples)
    top = max(spread.value(float(t), i) for t in grid)
    for _ in range(rounds):
        target = (1 + tol) * top
        got, bad = interval_check(lambda a, b: spread.bound(a, b, i) / target - 1.0,
                                  lambda t: spread.value(t, i) / target - 1.0, 0.0, end,
                                  tol / (2 * (1 + tol)), budget, math.inf)
        if got > 0:
            return top, True
        if bad is None:
            break
        top = max(top, spread.value(bad, i))
    return top, False


def _result(status, P, delta, rows: _Rows, sys, certificate, stats=None, tol: float = 1e-3,
            budget: int = 4000) -> SafeSet:
    R, bounds = rows.closed
    count = len(bounds) + len(rows.y)
    if not status.certified or P is None:
        return SafeSet(status, 0.0, delta, None, rows.H, rows.b, np.zeros(count), certificate, stats)
    reach = np.einsum("ij,ji->i", R, scipy.linalg.cho_solve(scipy.linalg.cho_factor(P), R.T))
    levels = list(bounds ** 2 / reach)
    if len(rows.y):
        # outputs move between updates: the largest spread over [0, delta], in the normalised loop
        norm = normalise(sys)
        d, nsys = norm.d, norm.system
        Bn, Kn = nsys.require_input_data("a safe set")
        n, m = Bn.shape
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = nsys.A, Bn
        T = np.vstack([np.eye(n), -Kn])
        Pn = P * d[:, None] * d[None, :]
        flow = HeldSpread(M, T @ np.linalg.solve(Pn, T.T), np.vstack([(rows.C * d[None, :]).T, rows.D.T]))
        for i, y in enumerate(rows.y):
            top, proved = _peak(flow, i, norm.time(delta), tol, budget)
            if not proved:
                return SafeSet(Status.BUDGET_SPENT, 0.0, delta, None, rows.H, rows.b, np.zeros(count), certificate,
                               stats)
            levels.append(y * y / ((1 + tol) * top))
    out = np.array(levels) * (1 - ROUNDING)
    out.setflags(write=False)
    return SafeSet(status, float(out.min()), delta, P, rows.H, rows.b, out, certificate, stats)


def safe_level(
    sys: SampledDataSystem,
    H: ArrayLike,
    b: ArrayLike,
    delta: float,
    *,
    input_bounds: ArrayLike | None = None,
    output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    certificate: Certificate | None = None,
    tol: float = 1e-3,
    budget: int = 4000,
) -> SafeSet:
    """The largest level set of a lifted certificate whose held trajectories stay in ``{H x <= b}``.

    Parameters
    ----------
    sys : SampledDataSystem
        A plant and a static gain.
    H : array_like, shape (nrows, nstates)
        Rows of the safe polytope ``H x <= b`` (user coordinates).
    b : array_like, shape (nrows,)
        Its offsets, all > 0.
    delta : float
        Longest hold, > 0.
    input_bounds : array_like, shape (ninputs,), optional
        ``|u_j| <= input_bounds[j]`` for the held input ``u = -K x_k`` (inf: unbounded).
    output_bounds : (C, D, y), optional
        ``C x(t) + D u(t) <= y`` at every time, shapes (noutputs, nstates),
        (noutputs, ninputs), (noutputs,), ``y > 0`` (an acceleration, for
        instance). Such an output moves between updates: its largest value
        over the hold is proved on ``[0, delta]`` by Taylor models of the held
        flow (:class:`~sampledata.lmi._taylor.HeldSpread`), to the factor ``1 + tol``.
    certificate : Certificate, optional
        A lifted certificate of `sys` (``Form.LIFTED``) for at least `delta`;
        :func:`~sampledata.lifted_certificate` at `delta` when not given.
    tol : float, optional
        Relative accuracy of the outputs' proved maxima (their levels are at most this much below the largest).
    budget : int, optional
        Interval splits per output and attempt; an undecided output leaves the set not certified.

    Returns
    -------
    SafeSet
        The level (module notes); 0 with the reason in ``status`` when there is none.
    """
    delta = as_positive(delta, "delta")
    tol = as_positive(tol, "tol")
    as_count(budget, "budget", 2)
    rows = _polytope(sys, H, b, input_bounds, output_bounds)
    if certificate is None:
        certificate = lifted_certificate(sys, delta)
    elif (not isinstance(certificate, Certificate) or certificate.form is None
          or certificate.form.name != "LIFTED" or certificate.delta < delta):
        raise InvalidValueError(f"certificate must be a lifted Certificate (Form.LIFTED) of sys for a hold of at "
                                f"least delta={delta:g}")
    P = certificate.matrices.get("P") if certificate.certified else None
    return _result(certificate.status, None if P is None else sym(np.asarray(P, dtype=float)), delta, rows, sys,
                   certificate, None, tol, budget)


def largest_safe_set(
    sys: SampledDataSystem,
    H: ArrayLike,
    b: ArrayLike,
    delta: float,
    *,
    shape: ArrayLike | None = None,
    input_bounds: ArrayLike | None = None,
    output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    grid_size: int = 10,
    solver: str | None = None,
    rounds: int = 3,
    tol: float = 1e-3,
    budget: int = 4000,
) -> SafeSet:
    """A lifted certificate chosen to make its safe level set large, certified and measured as :func:`safe_level`.

    Parameters
    ----------
    sys, H, b, delta, input_bounds, output_bounds, tol, budget
        As for :func:`safe_level`.
    shape : array_like, optional
        What "large" means: a direction, shape (nstates,), for the longest
        segment ``s d`` inside the set; a positive definite matrix ``W``,
        shape (nstates, nstates), for the largest ``{x^T W^{-1} x <= t}``
        inside it. Default: the identity (the largest ball).
    grid_size : int, optional
        Holds of the first SDP, equally spaced on ``[0, delta]`` (doubled each
        round the check fails); the outputs are bounded at the same holds.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who proposes ``Q = P^{-1}``.
    rounds : int, optional
        SDP solves at most.

    Returns
    -------
    SafeSet
        ``stats`` are the last SDP's; when no proposal certifies, the lifted
        certificate's own ``P`` (:func:`~sampledata.lifted_certificate`) is
        measured instead, so the result is never worse than :func:`safe_level`'s.
    """
    delta = as_positive(delta, "delta")
    tol = as_positive(tol, "tol")
    rows = _polytope(sys, H, b, input_bounds, output_bounds)
    for name, value, least in (("grid_size", grid_size, 2), ("rounds", rounds, 1), ("budget", budget, 2)):
        as_count(value, name, least)
    n = sys.nstates
    W = _shape(shape, n)
    if np.max(np.linalg.eigvals(sys.closed_loop_matrix).real) >= 0:
        return _result(Status.UNSTABLE_LOOP, None, delta, rows, sys, lifted_certificate(sys, delta))
    name = choose_solver(solver, n, dense=True)
    norm = normalise(sys)
    d, nsys = norm.d, norm.system
    # x = D z: Q_z = D^{-1} Q D^{-1}; a row h^T x = (D h)^T z; the shape alike
    R, bounds = rows.closed
    Wh = scipy.linalg.sqrtm(W / d[:, None] / d[None, :]).real
    outputs = (rows.C * d[None, :], rows.D, rows.y)
    stats, size, own = None, grid_size, None
    for _ in range(rounds):
        hs = np.linspace(0.0, norm.time(delta), size)
        blocks = _blocks(nsys, hs, R * d[None, :], bounds, outputs, np.linalg.inv(Wh))
        failure, stats, Qz, _ = solve_blocks(Stacked(((n, True),), n), blocks, np.zeros((n, n)), t_weight=1.0,
                                             solver=name)
        if failure is None and Qz is not None and np.linalg.eigvalsh(sym(Qz))[0] > 0:
            P = sym(np.linalg.inv(sym(Qz)) / d[:, None] / d[None, :])  # Q = D Q_z D, user coordinates
            cert = lifted_certificate(sys, delta, candidates=[P], rounds=1)
            Pc = cert.matrices.get("P")
            # the certificate returns its P rescaled: the proposal verified if it is a multiple of it
            if cert.certified and Pc is not None and np.allclose(Pc / np.linalg.norm(Pc), P / np.linalg.norm(P),
                                                                 rtol=1e-9, atol=1e-12):
                return _result(cert.status, sym(np.asarray(Pc, dtype=float)), delta, rows, sys, cert, stats, tol,
                               budget)
            if cert.certified and own is None:
                own = cert  # the certificate's own SDP succeeded where the proposal failed: the fallback
        size *= 2
    cert = own if own is not None else lifted_certificate(sys, delta)
    Pown = cert.matrices.get("P") if cert.certified else None
    return _result(cert.status, Pown, delta, rows, sys, cert, stats, tol, budget)


def _shape(shape: ArrayLike | None, n: int) -> NDArray[np.float64]:
    """The shape matrix ``W`` (positive definite) of :func:`largest_safe_set`."""
    if shape is None:
        return np.eye(n)
    arr = as_real_array(shape, "shape")
    if arr.ndim == 1:
        d = _direction(arr, n)
        # a segment: d d^T, made definite by a small ball so that t stays bounded
        return np.outer(d, d) + 1e-6 * float(d @ d) * np.eye(n)
    W = sym(as_matrix(arr, "shape", rows=n, cols=n, context="(nstates, nstates) or (nstates,)"))
    if np.linalg.eigvalsh(W)[0] <= 0:
        raise InvalidValueError("shape as a matrix must be symmetric positive definite")
    return W


def _blocks(nsys, hs, rows, bounds, outputs, Wih) -> list[Block]:
    """The SDP on ``Q`` (normalised): the lifted decrease per hold, the containment, ``W^-1/2 Q W^-1/2 >= t I``."""
    A, Acl, (_, K) = nsys.A, nsys.closed_loop_matrix, nsys.require_input_data("a safe set")
    n = A.shape[0]
    U1, U2 = np.eye(n, 2 * n), np.eye(n, 2 * n, n)
    C, D, ys = outputs
    blocks = []
    for h in hs:
        G = _G(A, h)[0]
        # [[G Z + Z^T G^T + gamma Q, sqrt(h) (G Z)^T], [sqrt(h) G Z, -Q]] <= 0 with Z = Acl Q (lifted_synthesis)
        L1 = Acl.T @ G.T @ (U1 + math.sqrt(h) * U2)
        blocks.append(Block(((L1, U1, 2.0), (U2, U2, -1.0), (U1, U1, DECREASE))))
        # an output g^T x + e^T u a time h after an update: (Phi(h)^T g - K^T e)^T Q (...) <= y^2
        Phi = np.eye(n) + h * G @ Acl
        for r, y in zip((Phi.T @ C.T - K.T @ D.T).T, ys):
            blocks.append(Block(((r[:, None], r[:, None], 1.0),), C=np.array([[y * y]])))
    for r, bound in zip(rows, bounds):
        blocks.append(Block(((r[:, None], r[:, None], 1.0),), C=np.array([[bound * bound]])))
    # a cap far above every row's reach keeps Q bounded where no row constrains it
    cap = 1e3 * float(np.max(bounds ** 2 / np.einsum("ij,ij->i", rows, rows)))
    I = np.eye(n)
    return blocks + [Block(((I, I, 1.0),), C=cap * I), Block(((Wih, Wih, -1.0),), tau=1.0)]
