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

A bounded disturbance, ``x' = A x - B K x_k + Bw w`` with ``|w_j(t)| <= w_j``:
between updates ``x(t_k + tau) = Phi(tau) x_k + int_0^tau e^{A r} Bw w dr``.
With the proved rates of :mod:`sampledata.lmi._decay`,
``Phi(tau)^T P Phi(tau) <= (1 - a tau) P`` and
``|P^(1/2) e^{A r} b_j| <= beta_j`` for ``tau, r`` in ``[0, delta]``,

    |x(t_k + tau)|_P <= sqrt(1 - a tau) |x_k|_P + tau sum_j beta_j w_j,

and since ``1 - sqrt(1 - a tau) >= a tau / 2`` the level set
``|x|_P <= r`` is never left, at any time and for any hold pattern, once
``r >= (2 / a) sum_j beta_j w_j``: it holds everything the disturbance reaches
from it (from the origin, say). The largest common bound that keeps the safe
level is ``w_max = sqrt(c) / sum_j (2 beta_j / a)``. The same argument covers
any term ``w(t)`` known to stay within the bounds while the state stays in the
set (the remainder of a linearisation, :mod:`traffic.safety`).

Not a certificate form of its own: the evidence is the lifted certificate
(``Form.LIFTED``, checked again by :func:`sampledata.verify_certificate`
whenever one is given), the levels follow from its ``P`` in closed form, and
the disturbance's rates are proved on every call. ``verify_certificate(sys,
safe_set)`` repeats all of it (:meth:`SafeSet.recheck`).

What it covers: the linear held loop ``x' = A x - B K x_k`` (with the bounded
disturbance when one is given), without reaction delay, every pattern of holds in ``(0, delta]``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .options import SAFE_SET_DEFAULTS, CertifyOptions
from .errors import DimensionError, InvalidValueError
from .lmi._decay import fastest_decay, peak, proved_decay, proved_push
from .lmi._taylor import HeldSpread
from .lmi.dense import Block, Stacked
from .lmi._rounds import Stop, doubled_grid, refine_rounds
from .lmi._static import held_integrals
from .lmi.lifted import lifted_certificate
from .lmi.recheck import verify_certificate
from .lmi.solve import choose_solver, solve_blocks
from .results import Certificate, Result, SolverStats, Status, Verifiable
from .scaling import normalise
from .system import SampledDataSystem
from .validation import as_count, as_matrix, as_positive, as_real_array, sym
from ._blas import one_blas_thread

__all__ = ["SafeSet", "safe_level", "largest_safe_set", "fastest_decay"]

#: Relative shave of every level against the rounding of ``h^T P^{-1} h`` (far above it, far below any tolerance).
ROUNDING = 1e-10

#: Decrease rate ``gamma`` of the SDP, in the normalised time unit (room for the interval check's margin).
DECREASE = 1e-3

#: With a disturbance, the decay rates tried: these fractions of :func:`fastest_decay`.
DECAY_FRACTIONS = (0.25, 0.5, 0.75)


@dataclass(frozen=True, repr=False)
class SafeSet(Result, Verifiable):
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
    disturbance : ndarray, shape (nstates, ndisturbances), or None
        ``Bw`` of a disturbance ``x' = A x + B u + Bw w`` (user coordinates).
    gains : ndarray, shape (ndisturbances,)
        ``2 beta_j / a``: with ``|w_j(t)| <= w_j`` at every time,
        ``{x^T P x <= (gains . w)^2}`` is invariant and holds everything the
        disturbance reaches from it (module notes); empty without a disturbance.
    decay : float
        The proved ``a`` (1/time unit of the plant): ``Phi(h)^T P Phi(h) <= (1 - a h) P``
        for every hold in ``[0, delta]`` (0 when not needed or not proved).
    w_max : float
        The largest bound ``|w_j(t)| <= w_max`` (every channel, every time)
        that keeps the set invariant: ``sqrt(level) / sum(gains)`` (0 when not proved).
    input_bounds : ndarray, shape (ninputs,), or None
        The held inputs' bounds asked for (inf: unbounded).
    output_bounds : (C, D, y) or None
        The outputs' bounds asked for.
    tol : float
        The relative accuracy of the outputs' proved maxima.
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
    disturbance: NDArray[np.float64] | None = field(default=None, compare=False)
    gains: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), compare=False)
    decay: float = 0.0
    w_max: float = 0.0
    input_bounds: NDArray[np.float64] | None = field(default=None, compare=False)
    output_bounds: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = field(
        default=None, compare=False)
    tol: float = 1e-3

    @property
    def certified(self) -> bool:
        return self.status.certified

    def recheck(self, loop: Any, *, margin: float, budget: int) -> SafeSet:
        """The set checked again for `loop`: its lifted certificate, then every level recomputed from its ``P``.

        Parameters
        ----------
        loop : SampledDataSystem
            The loop the set is of.
        margin : float
            Demanded of the lifted certificate.
        budget : int
            Interval splits of the certificate's check and of each proved maximum.

        Returns
        -------
        SafeSet
            Certified only if the certificate passes, ``P`` is its matrix and no
            level, rate or bound claimed exceeds the recomputed one.
        """
        cert = verify_certificate(loop, self.certificate, margin=margin, budget=budget)
        P = cert.matrices.get("P") if cert.certified and cert.delta >= self.delta else None
        if P is None or self.P is None or P.shape != self.P.shape or not np.array_equal(sym(P), self.P):
            status = cert.status if not cert.certified else Status.NOT_VERIFIED
            return dataclasses.replace(self, status=status, certificate=cert)
        rows = _polytope(loop, self.H, self.b, self.input_bounds, self.output_bounds, self.disturbance)
        fresh = _result(cert.status, self.P, self.delta, rows, loop, cert, None, self.tol, budget)
        slack = 1 + 1e-12  # the recomputation repeats the same operations: equal but for the summation order
        kept = (fresh.certified and self.level <= fresh.level * slack and self.w_max <= fresh.w_max * slack
                and self.decay <= fresh.decay * slack and self.row_levels.shape == fresh.row_levels.shape
                and bool(np.all(self.row_levels <= fresh.row_levels * slack))
                and bool(np.all(self.gains * slack >= fresh.gains)))
        return dataclasses.replace(self, status=Status.CERTIFIED if kept else Status.NOT_VERIFIED, certificate=cert)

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

    def reach(self, w: ArrayLike) -> float:
        """The level of an invariant set holding everything a disturbance ``|w_j(t)| <= w_j`` reaches from it.

        Parameters
        ----------
        w : float or array_like, shape (ndisturbances,)
            Bounds of the disturbance's channels, >= 0.

        Returns
        -------
        float
            ``(gains . w)^2``: from ``x^T P x <= `` it (the origin, say), the
            linear held loop stays there at every time, every hold pattern in
            ``(0, delta]``; inf when the gains are not proved.
        """
        if self.disturbance is None:
            raise InvalidValueError("this SafeSet has no disturbance (safe_level(..., disturbance=Bw))")
        v = as_real_array(w, "w").ravel()
        if np.ndim(w) == 0:
            v = np.full_like(self.gains, v[0])
        if v.shape != self.gains.shape or np.any(~(v >= 0)):
            raise InvalidValueError(f"w must be {self.gains.size} bounds >= 0 (one per column of the disturbance)")
        if not (self.w_max > 0):
            return math.inf
        return float(self.gains @ v) ** 2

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

    def plot(self, ax=None, states: tuple[int, int] = (0, 1)):
        """The set and the polytope's rows on the plane of two states, the others 0.

        A slice, not a projection: the slice of the level set lies inside the
        slice of the polytope exactly when the certified claim says so there.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.
        states : (int, int), optional
            The two states of the plane.

        Returns
        -------
        matplotlib Axes
        """
        from ._safe_plot import draw_slice

        return draw_slice(self, ax, states)

    def summary(self) -> str:
        """The level, its binding row and what it covers.

        Returns
        -------
        str
        """
        head = f"SafeSet for every hold pattern up to {self.delta:g}"
        if not self.certified:
            return f"{head}: {self.status.message}"
        if self.disturbance is None:
            covered = "no disturbance"
        elif self.w_max > 0:
            covered = (f"every disturbance |w_j(t)| <= {self.w_max:.4g} through Bw (x'Px decays at "
                       f"{self.decay:.4g} per time unit)")
        else:
            covered = "no disturbance (its push on x'Px was not proved: w_max = 0)"
        return (f"{head}: x'Px <= {self.level:.6g} (largest ball: radius {self.radius:.4g}), "
                f"row {self.binding} binding\n"
                f"  claim: from the set, H x(t) <= b (and the input and output bounds) at every time, intersample "
                f"included, for the linear held loop, every sequence of holds in (0, {self.delta:g}], {covered}")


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
    Bw: NDArray[np.float64] | None = None
    inputs: NDArray[np.float64] | None = None
    outputs: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None

    def asked(self, tol: float) -> dict[str, Any]:
        """The bounds as asked for, kept on the result to check it again."""
        return dict(input_bounds=self.inputs, output_bounds=self.outputs, tol=tol)

    @property
    def closed(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The rows of ``x_k`` alone and their bounds (the level set's own extent decides them)."""
        return np.vstack([self.H, self.K]), np.r_[self.b, self.u]


def _polytope(sys: SampledDataSystem, H: ArrayLike, b: ArrayLike, input_bounds: ArrayLike | None,
              output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None,
              disturbance: ArrayLike | None = None) -> _Rows:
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
    Bw = None
    if disturbance is not None:
        arr = as_real_array(disturbance, "disturbance")
        Bw = as_matrix(arr[:, None] if arr.ndim == 1 else arr, "disturbance", rows=n,
                       context="(nstates, ndisturbances)")
        if np.any(~np.any(Bw != 0, axis=0)):
            raise InvalidValueError("every column of disturbance must be nonzero")
        if len(y):
            raise InvalidValueError("output_bounds with a disturbance are not supported (the output's peak "
                                    "between updates is proved for the undisturbed loop only)")
    return _Rows(Hm, bv, K[bounded], u[bounded], C, D, y, Bw, u, None if output_bounds is None else (C, D, y))


def _offsets(b: ArrayLike, name: str, rows: int, of: str) -> NDArray[np.float64]:
    bv = as_real_array(b, name).ravel()
    if bv.size != rows:
        raise DimensionError(f"{name} has {bv.size} entries; expected {rows} to match the rows of {of}")
    if np.any(~(bv > 0)):
        raise InvalidValueError(f"every entry of {name} must be > 0 (the origin strictly inside the safe set)")
    return bv


def _result(status, P, delta, rows: _Rows, sys, certificate, stats=None, tol: float = 1e-3,
            budget: int = SAFE_SET_DEFAULTS.budget) -> SafeSet:
    R, bounds = rows.closed
    count = len(bounds) + len(rows.y)
    none = () if rows.Bw is None else (rows.Bw, np.full(rows.Bw.shape[1], math.inf))
    asked = rows.asked(tol)
    if not status.certified or P is None:
        return SafeSet(status, 0.0, delta, None, rows.H, rows.b, np.zeros(count), certificate, stats, *none, **asked)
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
            top, proved = peak(functools.partial(flow.value, i=i), functools.partial(flow.bound, i=i),
                               norm.time(delta), tol, budget)
            if not proved:
                return SafeSet(Status.BUDGET_SPENT, 0.0, delta, None, rows.H, rows.b, np.zeros(count), certificate,
                               stats, *none, **asked)
            levels.append(y * y / ((1 + tol) * top))
    out = np.array(levels) * (1 - ROUNDING)
    out.setflags(write=False)
    level = float(out.min())
    if rows.Bw is None:
        return SafeSet(status, level, delta, P, rows.H, rows.b, out, certificate, stats, **asked)
    return SafeSet(status, level, delta, P, rows.H, rows.b, out, certificate, stats, rows.Bw,
                   *_disturbance(sys, P, delta, rows.Bw, level, tol, budget), **asked)


def _disturbance(sys, P, delta, Bw, level, tol, budget) -> tuple[NDArray[np.float64], float, float]:
    """``(gains, decay, w_max)`` of a certificate ``P`` for the disturbance ``Bw`` (module notes), normalised."""
    norm = normalise(sys)
    d, nsys, end = norm.d, norm.system, norm.time(delta)
    Pn = P * d[:, None] * d[None, :]
    a = proved_decay(nsys.A, nsys.closed_loop_matrix, Pn, end, budget)
    push = proved_push(nsys.A, Pn, Bw / d[:, None] / norm.c, end, tol, budget) if a > 0 else None
    if push is None:
        return np.full(Bw.shape[1], math.inf), a * norm.c, 0.0
    gains = 2 * push / a * (1 + ROUNDING)
    gains.setflags(write=False)
    return gains, a * norm.c, math.sqrt(level) / float(gains.sum())


@one_blas_thread
def safe_level(
    sys: SampledDataSystem,
    H: ArrayLike,
    b: ArrayLike,
    delta: float,
    *,
    input_bounds: ArrayLike | None = None,
    output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    disturbance: ArrayLike | None = None,
    certificate: Certificate | None = None,
    tol: float = 1e-3,
    budget: int = SAFE_SET_DEFAULTS.budget,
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
    disturbance : array_like, shape (nstates, ndisturbances) or (nstates,), optional
        ``Bw`` of a bounded disturbance, ``x' = A x + B u + Bw w``: the result
        also gives the largest ``w_max`` such that every ``|w_j(t)| <= w_max``
        keeps the set invariant, and the gains of :meth:`SafeSet.reach`
        (module notes). Not with `output_bounds`.
    certificate : Certificate, optional
        A lifted certificate of `sys` (``Form.LIFTED``) for at least `delta`,
        checked again from its ``P`` (:func:`~sampledata.verify_certificate`);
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
    rows = _polytope(sys, H, b, input_bounds, output_bounds, disturbance)
    if certificate is None:
        certificate = lifted_certificate(sys, delta)
    elif (not isinstance(certificate, Certificate) or certificate.form is None
          or certificate.form.name != "LIFTED" or certificate.delta < delta):
        raise InvalidValueError(f"certificate must be a lifted Certificate (Form.LIFTED) of sys for a hold of at "
                                f"least delta={delta:g}")
    else:
        certificate = verify_certificate(sys, certificate, budget=budget)  # a status is not evidence: check P again
    P = certificate.matrices.get("P") if certificate.certified else None
    return _result(certificate.status, None if P is None else sym(np.asarray(P, dtype=float)), delta, rows, sys,
                   certificate, None, tol, budget)


@one_blas_thread
def largest_safe_set(
    sys: SampledDataSystem,
    H: ArrayLike,
    b: ArrayLike,
    delta: float,
    *,
    shape: ArrayLike | None = None,
    input_bounds: ArrayLike | None = None,
    output_bounds: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    disturbance: ArrayLike | None = None,
    decay: float | None = None,
    grid_size: int = SAFE_SET_DEFAULTS.grid_size,
    solver: str | None = SAFE_SET_DEFAULTS.solver,
    rounds: int = SAFE_SET_DEFAULTS.rounds,
    key: Callable[[SafeSet], Any] | None = None,
    tol: float = 1e-3,
    budget: int = SAFE_SET_DEFAULTS.budget,
) -> SafeSet:
    """A lifted certificate chosen to make its safe level set large, certified and measured as :func:`safe_level`.

    Parameters
    ----------
    sys, H, b, delta, input_bounds, output_bounds, disturbance, tol, budget
        As for :func:`safe_level`.
    shape : array_like, optional
        What "large" means: a direction, shape (nstates,), for the longest
        segment ``s d`` inside the set; a positive definite matrix ``W``,
        shape (nstates, nstates), for the largest ``{x^T W^{-1} x <= t}``
        inside it. Default: the identity (the largest ball).
    decay : float, optional
        The decay rate ``gamma`` the SDP demands, ``Phi(h) Q Phi(h)^T <= (1 - gamma h) Q``
        (1/time unit of the plant, >= 0). Default: a small rate (1e-3 in the
        loop's own time unit) that leaves the set as large as it can be; with a
        `disturbance`, a quarter, a half and three quarters of the largest
        rate any quadratic function can have, ``min_h (1 - rho(Phi(h))^2) / h``,
        each tried and the largest ``w_max`` kept (a faster decay resists the
        disturbance, a slower one leaves a larger set).
    grid_size : int, optional
        Holds of the first SDP, equally spaced on ``[0, delta]`` (doubled each
        round the check fails); the outputs are bounded at the same holds.
    solver : {"auto", "DENSE", "CLARABEL", "SCS"}, optional
        Who proposes ``Q = P^{-1}``.
    rounds : int, optional
        SDP solves at most per decay rate, each on a grid twice as fine (:mod:`sampledata.options`).
    key : callable, optional
        With several decay rates, which verified set is kept: the one with
        the largest ``key(safe_set)`` (default ``(w_max, level)``; a caller's
        own measure, a braking depth say).

    Returns
    -------
    SafeSet
        ``stats`` are the last SDP's; when no proposal certifies, the lifted
        certificate's own ``P`` (:func:`~sampledata.lifted_certificate`) is
        measured instead, so the result is never worse than :func:`safe_level`'s.
    """
    delta = as_positive(delta, "delta")
    tol = as_positive(tol, "tol")
    rows = _polytope(sys, H, b, input_bounds, output_bounds, disturbance)
    options = CertifyOptions(grid_size=grid_size, rounds=rounds, budget=budget, solver=solver)
    n = sys.nstates
    W = _shape(shape, n)
    if np.max(np.linalg.eigvals(sys.closed_loop_matrix).real) >= 0:
        return _result(Status.UNSTABLE_LOOP, None, delta, rows, sys, lifted_certificate(sys, delta), tol=tol)
    name = choose_solver(options.solver, n, dense=True)
    norm = normalise(sys)
    d, nsys = norm.d, norm.system
    if decay is not None:
        rates = [as_positive(decay, "decay", allow_zero=True) / norm.c]
    elif rows.Bw is None:
        rates = [DECREASE]
    else:
        top = fastest_decay(sys, delta, options.grid_size) / norm.c
        rates = [f * top for f in DECAY_FRACTIONS]
    # x = D z: Q_z = D^{-1} Q D^{-1}; a row h^T x = (D h)^T z; the shape alike
    R, bounds = rows.closed
    Wih = np.linalg.inv(scipy.linalg.sqrtm(W / d[:, None] / d[None, :]).real)
    outputs = (rows.C * d[None, :], rows.D, rows.y)
    measure: Callable[[SafeSet], Any] = key if key is not None else (lambda got: (got.w_max, got.level))
    best: SafeSet | None = None
    kept: Any = None
    own, stats = None, None
    for gamma in rates:

        def propose(hs, gamma=gamma):
            nonlocal stats
            blocks = _blocks(nsys, np.asarray(hs), R * d[None, :], bounds, outputs, Wih, gamma)
            failure, stats, Qz, _ = solve_blocks(Stacked(((n, True),), n), blocks, np.zeros((n, n)),
                                                 t_weight=1.0, solver=name)
            if failure is not None or Qz is None or not np.linalg.eigvalsh(sym(Qz))[0] > 0:
                return Stop(None)  # infeasible at this rate: a finer grid only adds rows
            return sym(np.linalg.inv(sym(Qz)) / d[:, None] / d[None, :])  # Q = D Q_z D, user coordinates

        def check(P, hs):
            nonlocal own
            cert = lifted_certificate(sys, delta, candidates=[P], rounds=1)
            Pc = cert.matrices.get("P")
            # the certificate returns its P rescaled: the proposal verified if it is a multiple of it
            if cert.certified and Pc is not None and np.allclose(Pc / np.linalg.norm(Pc), P / np.linalg.norm(P),
                                                                 rtol=1e-9, atol=1e-12):
                return _result(cert.status, sym(np.asarray(Pc, dtype=float)), delta, rows, sys, cert, stats, tol,
                               options.budget), None
            if cert.certified and own is None:
                own = cert  # the certificate's own SDP succeeded where the proposal failed: the fallback
            return None, None

        got = refine_rounds(propose, check, np.linspace(0.0, norm.time(delta), options.grid_size), options.rounds,
                            doubled_grid, done=lambda result: result is not None)
        if got is not None:
            here = measure(got)
            if best is None or here > kept:
                best, kept = got, here
    if best is not None:
        return best
    cert = own if own is not None else lifted_certificate(sys, delta)
    Pown = cert.matrices.get("P") if cert.certified else None
    return _result(cert.status, Pown, delta, rows, sys, cert, stats, tol, options.budget)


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


def _blocks(nsys, hs, rows, bounds, outputs, Wih, gamma) -> list[Block]:
    """The SDP on ``Q`` (normalised): the lifted decrease per hold, the containment, ``W^-1/2 Q W^-1/2 >= t I``."""
    A, Acl, (_, K) = nsys.A, nsys.closed_loop_matrix, nsys.require_input_data("a safe set")
    n = A.shape[0]
    U1, U2 = np.eye(n, 2 * n), np.eye(n, 2 * n, n)
    C, D, ys = outputs
    blocks = []
    for h in hs:
        G = held_integrals(A, h)[0]
        # [[G Z + Z^T G^T + gamma Q, sqrt(h) (G Z)^T], [sqrt(h) G Z, -Q]] <= 0 with Z = Acl Q (lifted_synthesis)
        L1 = Acl.T @ G.T @ (U1 + math.sqrt(h) * U2)
        blocks.append(Block(((L1, U1, 2.0), (U2, U2, -1.0), (U1, U1, gamma))))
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
