"""The jitter margin: how much may the reaction delay vary from update to update?

A static gain samples every ``period`` seconds (or with holds in
``[shortest, period]``); each instruction acts after a delay in
``[L, L + J]``, different at every update. The jitter margin is the largest
``J`` for which the loop is stable whatever the delays do. Three numbers bound
it (Cervin, Lincoln, Eker, Arzen and Buttazzo 2004):

* ``lifted``: the largest ``J`` with a verified lifted certificate on the box
  of holds and delays (``Form.LIFTED_JITTER``), found by bisection; it needs
  ``L + J <= shortest`` (one instruction pending at most);
* ``frequency``: the small-gain test of Kao and Lincoln (Automatica 2004) for
  periodic sampling. The instruction ``u_k`` acts ``delta_k`` after the
  nominal ``L``, so the plant's input differs from the nominal loop's by
  ``e = -(u_k - u_{k-1})`` on a window of ``delta_k <= J`` seconds, and
  ``||e||^2 <= J ||u_k - u_{k-1}||^2``. The samples of the plant's response to
  ``e`` alias, so the nominal loop maps ``e`` to ``u_k - u_{k-1}`` with gain at
  most ``sup_w sqrt(S(w) / h)``,

      S(w) = sum_k ||(1 - e^{-iw}) (I + K P_L(e^{iw}))^{-1} K (i (w + 2 pi k) / h - A)^{-1} B||^2,

  ``P_L`` the discrete transfer of the delayed hold, so the loop is stable if
  ``J < min(h, h / sup_w S(w))`` (``J < h`` keeps the windows apart; for a
  SISO loop it is the test's ``|P_alias C / (1 + P_ZOH C)| < 1 / (sqrt(J / h) |e^{iw} - 1|)``).
  Every alias is summed in closed form (:func:`alias_sums`, Parseval on one
  period). The supremum is proved, not sampled: around every frequency
  ``w_c`` of a grid the resolvents move by at most what a perturbation bound
  allows (``||(zI - Phi)^-1|| <= r_c / (1 - delta r_c)`` for
  ``|z - z_c| <= delta``, and the same for ``(I + K P_L)^-1``), which bounds
  ``sqrt S`` on the whole arc; the arc with the largest bound is split until
  the bound is within ``FREQUENCY_RTOL`` of the largest value seen (or the
  budget is spent, leaving a smaller, still proved margin). The quadrature of
  ``int_0^h`` adds its own proved error;
* ``upper``: the least ``J`` at which a *constant* delay ``L + J`` makes the
  periodic loop unstable. The scan proves every constant delay below it
  stable (on each interval of delays the lifted map is contracting in the
  norm of its centre's discrete Lyapunov equation, the map's change bounded
  by ``e^{mu h} ||B_d||`` per second of delay), so it cannot step over an
  unstable window; ``upper`` is unstable itself (a spectral radius at least 1)
  and lies within ``resolution / 16`` of the last delay proved stable.
  ``upper_proved`` is False when the scan's budget ran out first (``upper`` is
  then the scan's estimate).

Both sufficient tests are below the true margin, and the true margin is below
``upper``.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .errors import InvalidValueError, warn
from .exact import spectral_radius
from .lmi.jitter import JitterCertificate
from .lmi._interval import log_norm
from .lmi.lifted import lifted_certificate
from .results import AnswerKind, Result
from .search import Deadline
from .specs import Delay
from .system import SampledDataSystem
from .validation import as_positive, sym
from ._blas import one_blas_thread

__all__ = ["JitterMargin", "jitter_margin"]

#: Frequencies of the Kao-Lincoln test's first grid on [0, pi], half log-spaced, half equally spaced.
FREQUENCIES = 2000
#: The proved supremum is refined until within this of the largest value seen.
FREQUENCY_RTOL = 1e-5
#: Frequencies evaluated at most by the refinement, beyond the grid.
FREQUENCY_BUDGET = 20_000
#: Interval checks at most of the constant-delay scan.
DELAY_BUDGET = 20_000


@dataclass(frozen=True, repr=False)
class JitterMargin(Result):
    """How much the reaction delay may vary: the certified, frequency-domain and exact bounds (:func:`jitter_margin`).

    Attributes
    ----------
    delay : float
        The shortest delay ``L``.
    period : float
        The longest hold (the sampling period).
    shortest : float
        The shortest hold of the lifted certificate (``period``: periodic sampling).
    lifted : float
        The largest ``J`` certified by the lifted maps on the box
        (``nan`` if not computed, 0 if none).
    frequency : float
        Kao and Lincoln's small-gain margin at the period (``nan`` if not computed).
    upper : float
        The least ``J`` whose constant delay ``L + J`` is unstable at the
        period (exact; ``inf`` if none up to ``MAX_DELAY_PERIODS`` periods).
    certificate : JitterCertificate or None
        The lifted certificate at ``lifted``.
    probes : tuple of (float, bool)
        Every ``J`` the lifted search tried and whether it was certified.
    upper_proved : bool
        Every constant delay in ``[L, L + upper)`` proved stable (up to ``resolution / 16`` below ``upper``).
    frequency_supremum : float
        The proved upper bound of ``sup_w S(w)`` behind ``frequency`` (nan if not computed).
    frequency_evaluations : int
        Frequencies at which ``S`` was evaluated.
    spent : bool
        True when the time limit stopped a search: each bound is then what was proved by that time.
    """

    delay: float
    period: float
    shortest: float
    lifted: float
    frequency: float
    upper: float
    certificate: JitterCertificate | None
    probes: tuple[tuple[float, bool], ...]
    upper_proved: bool = True
    frequency_supremum: float = math.nan
    frequency_evaluations: int = 0
    spent: bool = False

    @property
    def kind(self) -> AnswerKind:
        """``CERTIFIED``: ``lifted`` and ``frequency`` are proved margins, ``upper`` a proved bound."""
        return AnswerKind.CERTIFIED

    def summary(self) -> str:
        """The three bounds of the jitter margin.

        Returns
        -------
        str
        """
        holds = f"period {self.period:g}" if self.shortest == self.period else \
            f"holds in [{self.shortest:g}, {self.period:g}]"
        return (f"JitterMargin at delay L = {self.delay:g}, {holds}\n"
                f"  lifted certificate: every delay in [L, L + {self.lifted:.4g}] ({len(self.probes)} probes)\n"
                f"  Kao-Lincoln (small gain, periodic): J < {self.frequency:.4g}\n"
                f"  upper bound (a constant delay unstable): J < {self.upper:.4g}"
                f"{'' if self.upper_proved else ' (an estimate: the scan spent its budget)'}"
                f"{chr(10) + '  the time limit stopped the search' if self.spent else ''}")


#: Constant delays scanned for the upper bound, in periods.
MAX_DELAY_PERIODS = 8


@one_blas_thread
def jitter_margin(loop: SampledDataSystem, reaction_delay: float, hold: float | None = None, *,
                  shortest: float | None = None, method: str = "both", resolution: float | None = None,
                  frequencies: int = FREQUENCIES, time_limit: float | None = None, period: float | None = None,
                  **options) -> JitterMargin:
    """The largest variation ``J`` of the reaction delay, every delay in ``[L, L + J]``, that keeps the loop stable.

    Parameters
    ----------
    loop : SampledDataSystem
        A static gain built from a plant (``B`` and ``K``).
    reaction_delay : float
        The shortest reaction delay ``L``, >= 0.
    hold : float
        The sampling period ``h`` (the longest hold of the lifted certificate), > 0.
    shortest : float, optional
        The shortest hold of the lifted certificate (`hold` by default:
        periodic sampling, the frequency test's setting).
    method : {"both", "lifted", "frequency"}, optional
        Which sufficient test to run (the exact upper bound always is).
    resolution : float, optional
        The lifted search's resolution in ``J`` (``hold / 200`` by default).
    frequencies : int, optional
        Grid points of the frequency test.
    time_limit : float, optional
        Seconds for the three searches together; once spent no new step
        starts and each bound is what was proved by then (``spent`` True).
    period : float, optional
        Deprecated spelling of `hold`; warns.
    **options
        Passed to :func:`lifted_certificate` (``grid_size``, ``budget``, ...).

    Returns
    -------
    JitterMargin
    """
    B, K = loop.require_input_data("the jitter margin")
    L = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    name = "hold"
    if period is not None:
        if hold is not None:
            raise InvalidValueError("give hold alone (period is its deprecated spelling)")
        warn("jitter_margin(loop, L, period=h) is deprecated: jitter_margin(loop, reaction_delay, hold)",
             DeprecationWarning)
        hold, name = period, "period"
    if hold is None:
        raise InvalidValueError("hold (the sampling period) is required")
    period = as_positive(hold, name)
    shortest = period if shortest is None else as_positive(shortest, "shortest")
    if shortest > period:
        raise InvalidValueError(f"shortest={shortest:g} exceeds {name}={period:g}")
    if method not in ("both", "lifted", "frequency"):
        raise InvalidValueError(f"method must be 'both', 'lifted' or 'frequency'; got {method!r}")
    if isinstance(frequencies, bool) or not isinstance(frequencies, (int, np.integer)) or frequencies < 10:
        raise InvalidValueError(f"frequencies must be an integer >= 10; got {frequencies!r}")
    resolution = period / 200 if resolution is None else as_positive(resolution, "resolution")
    deadline = Deadline(time_limit)
    upper, proved = _constant_delay_limit(loop, L, period, resolution, deadline)
    frequency, supremum, evaluations = math.nan, math.nan, 0
    if method != "lifted":  # the small-gain test needs the nominal loop stable
        if upper > 0:
            frequency, supremum, evaluations = _kao_lincoln(loop.A, B, K, L, period, int(frequencies), deadline)
        else:
            frequency = 0.0
    lifted, cert, probes = math.nan, None, []  # type: ignore[var-annotated]
    if method != "frequency":
        lifted, cert, probes = _lifted_search(loop, L, period, shortest, min(upper, shortest - L), resolution,
                                              options, deadline)
    return JitterMargin(L, period, shortest, lifted, frequency, upper, cert, tuple(probes), proved, supremum,
                        evaluations, deadline.spent)


def _switch(loop: SampledDataSystem, h: float, d: int) -> NDArray[np.float64]:
    """``B_d`` of ``Phi(r) = Phi_0 + E_x^T Gamma(h - r) B_d`` at the delay ``d h + r`` (``delayed_map``).

    With no full hold pending (``d = 0``) ``Gamma(h - r)`` multiplies ``B (u_k - u_{k-1})``,
    ``u_k = -K x_k``; otherwise ``B (u_{k-d} - u_{k-d-1})`` from two pending slots.
    """
    B, K = loop.require_input_data("the jitter margin")
    n, m = B.shape
    Bd = np.zeros((n, n + (d + 1) * m))
    if d == 0:
        Bd[:, :n], Bd[:, n:] = -B @ K, -B
    else:
        Bd[:, n + (d - 1) * m:n + d * m], Bd[:, n + d * m:] = B, -B
    return Bd


def _contracting(loop: SampledDataSystem, h: float, d: int, a: float, b: float) -> bool:
    """Whether every constant delay in ``[a, b]`` (the segment of ``d`` pending holds) is proved stable.

    At the centre ``c``, ``P`` of ``(Phi / r)^T P (Phi / r) - P = -I`` with ``r = (1 + rho) / 2``
    gives ``||Phi(c)||_P < r``. With ``Phi'(s) = -E_x^T e^{A(h - s)} B_d`` (exact at ``c``) and
    ``||Phi''||_P <= sqrt(cond P) ||A|| ||B_d|| e^{mu h}``, Taylor's theorem bounds
    ``||Phi(s)||_P`` on the interval; below 1 it proves ``rho(Phi(s)) < 1`` for every ``s``.
    """
    c = (a + b) / 2
    Phi = loop.delayed_lifted_matrix(h, c)
    rho = max(abs(np.linalg.eigvals(Phi)))
    if rho >= 1:
        return False
    try:
        r = (1 + rho) / 2
        P = sym(scipy.linalg.solve_discrete_lyapunov(Phi.T / r, np.eye(Phi.shape[0])))
        w, U = np.linalg.eigh(P)
    except (np.linalg.LinAlgError, ValueError):
        return False
    if not w[0] > 0:
        return False
    half, ihalf = (U * np.sqrt(w)) @ U.T, (U / np.sqrt(w)) @ U.T
    A = np.asarray(loop.A)
    n = A.shape[0]
    Bd = _switch(loop, h, d)
    slope = np.zeros_like(Phi)
    slope[:n] = -scipy.linalg.expm(A * (h - (c - d * h))) @ Bd
    x = (b - a) / 2
    curvature = (math.sqrt(w[-1] / w[0]) * float(np.linalg.norm(A, 2)) * float(np.linalg.norm(Bd, 2))
                 * math.exp(min(log_norm(A) * h, 700.0)))
    bound = (float(np.linalg.norm(half @ Phi @ ihalf, 2)) + x * float(np.linalg.norm(half @ slope @ ihalf, 2))
             + x * x / 2 * curvature)
    return bound < 1


def _constant_delay_limit(loop: SampledDataSystem, L: float, h: float, resolution: float,
                          deadline: Deadline) -> tuple[float, bool]:
    """The least ``J`` with ``rho(Phi_{L + J}(h)) >= 1``, every smaller one proved stable (module notes).

    Returns ``(J, proved)``; ``J`` is inf when every delay up to ``MAX_DELAY_PERIODS`` periods is proved stable.
    """
    def unstable(J: float) -> bool:
        return spectral_radius(loop, h, reaction_delay=L + J) >= 1.0

    if unstable(0.0):
        return 0.0, True
    top = MAX_DELAY_PERIODS * h
    J, width, checks = 0.0, h / 16, 0
    floor = max(1e-12 * h, 1e-15 * (L + top))
    while J < top:
        sigma = L + J
        d = int(math.floor(sigma / h + 1e-12))
        end = min(top, (d + 1) * h - L)  # the segment of d pending instructions ends there
        b = min(J + width, end)
        if b <= J:  # rounding at a segment's end
            b = min(J + floor, top)
        checks += 1
        if checks > DELAY_BUDGET or deadline.expired():
            return J, False
        if _contracting(loop, h, d, L + J, L + b):
            J, width = b, 2 * width
            continue
        if b - J <= resolution / 16:  # near a crossing the intervals shrink: look one step of resolution ahead
            step = min(J + resolution / 16, top)
            if unstable(step):
                return step, True
            if b - J <= floor:
                return J, False
        width = (b - J) / 2
    return math.inf, True


def _lifted_search(loop: SampledDataSystem, L: float, period: float, shortest: float, cap: float,
                   resolution: float, options: dict, deadline: Deadline
                   ) -> tuple[float, JitterCertificate | None, list]:
    """Bisection on ``J`` in ``(0, cap]`` with the box certificate; every probe recorded."""
    probes: list[tuple[float, bool]] = []
    if cap <= 0:
        return 0.0, None, probes
    best: JitterCertificate | None = None

    def certified(J: float) -> bool:
        nonlocal best
        known = [] if best is None else [np.asarray(best.matrices["P"])]  # often still good a little further
        # L + J may round an ulp above `shortest`: the box ends there
        cert = lifted_certificate(loop, period, reaction_delay=Delay.range(L, min(L + J, shortest)),
                                  shortest=shortest, candidates=known, **options)
        probes.append((J, cert.certified))
        if cert.certified and (best is None or J > best.longest_delay - L):
            best = cert  # type: ignore[assignment]
        return cert.certified

    lo, hi = 0.0, cap
    if deadline.expired():
        return 0.0, best, probes
    if certified(hi):
        return hi, best, probes
    while hi - lo > resolution and not deadline.expired():  # log2(cap / resolution) certificates at most
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if certified(mid) else (lo, mid)
    return lo, best, probes


def _kao_lincoln(A: NDArray[np.float64], B: NDArray[np.float64], K: NDArray[np.float64], L: float, h: float,
                 frequencies: int, deadline: Deadline) -> tuple[float, float, int]:
    """``min(h, h / sup_w S(w))`` with the supremum proved (module notes); the supremum and the evaluations."""
    alias = _Alias(A, B, K, L, h)
    grid = np.unique(np.concatenate([[0.0], np.geomspace(1e-4, np.pi, frequencies // 2),
                                     np.linspace(np.pi / frequencies, np.pi, frequencies - frequencies // 2)]))
    parts = [alias.parts(float(w)) for w in grid]
    edges = np.concatenate([[0.0], (grid[1:] + grid[:-1]) / 2, [np.pi]])
    arcs = [(float(w), float(max(w - lo, hi - w)), p) for w, lo, hi, p in zip(grid, edges[:-1], edges[1:], parts)]
    heap = [(-alias.bound(p, r), w, r, p) for w, r, p in arcs]
    heapq.heapify(heap)
    seen = max(p[0] for p in parts)
    evaluations = len(grid)
    while heap and evaluations < frequencies + FREQUENCY_BUDGET and not deadline.expired():
        top = -heap[0][0]
        if top <= seen * (1 + FREQUENCY_RTOL):
            break
        _, w, r, p = heapq.heappop(heap)
        third = r / 3
        for c in (w - 2 * third, w + 2 * third):
            if 0.0 <= c <= np.pi:
                q = alias.parts(c)
                evaluations += 1
                seen = max(seen, q[0])
                heapq.heappush(heap, (-alias.bound(q, third), c, third, q))
        heapq.heappush(heap, (-alias.bound(p, third), w, third, p))
    supremum = max(-heap[0][0], seen) if heap else seen
    if not math.isfinite(supremum):
        return 0.0, math.inf, evaluations
    return (min(h / supremum, h) if supremum > 0 else h), supremum, evaluations


#: Gauss-Legendre nodes per panel of ``int_0^h``; panels of at most ``1 / ||A||``, at most MAX_PANELS of them.
PANEL_NODES, MAX_PANELS = 8, 512


def alias_sums(A: NDArray[np.float64], B: NDArray[np.float64], K: NDArray[np.float64], L: float, h: float,
               omegas: NDArray[np.float64]) -> NDArray[np.float64]:
    """``S(w)`` of the module notes at each frequency, every alias summed (no truncation).

    With ``Omega_k = (w + 2 pi k) / h``, ``(i Omega_k - A)^{-1} = h C_k W`` where
    ``C_k = (1/h) int_0^h e^{At} e^{-i Omega_k t} dt`` are the Fourier
    coefficients of ``e^{At}`` on ``[0, h)`` continued by ``f(t + h) = e^{iw} f(t)``
    and ``W = (I - e^{Ah} e^{-iw})^{-1}``. Parseval then sums the aliases:

        sum_k ||T (i Omega_k - A)^{-1} B||_F^2 = h int_0^h ||T e^{At} W B||_F^2 dt,

    with ``T = (1 - e^{-iw}) (I + K P_L)^{-1} K``, which is ``h |z - 1|^2 int_0^h
    ||K C(z) e^{At} B||_F^2 dt`` with the closed loop's resolvent ``C(z)``
    (:class:`_Alias`); the integral is Gauss-Legendre on panels of at most
    ``1 / ||A||``, where ``e^{At}`` moves little. The Frobenius norm is the
    spectral one with one input and bounds it with several, so ``S`` is never
    underestimated.

    Parameters
    ----------
    A, B, K : ndarray
        The plant and the gain of ``u = -K x``.
    L : float
        The nominal delay.
    h : float
        The period.
    omegas : ndarray
        Frequencies in ``[0, pi]`` (rad per sample).

    Returns
    -------
    ndarray
    """
    alias = _Alias(A, B, K, L, h)
    return np.array([alias.parts(float(w))[0] for w in omegas])


#: Bernstein ellipse of the proved error of the quadrature of ``int_0^h``.
_RHO = 4.0


class _Alias:
    """``S(w)`` of the module notes, and a proved bound of it on an arc of frequencies around ``w``.

    Since ``e^{At}`` commutes with ``(zI - Phi)^-1`` and ``(I + X Y)^-1 X = X (I + Y X)^-1``,
    ``T e^{At} W B = (z - 1) K C(z) e^{At} B`` with ``C(z) = (zI - Phi + G(z) K)^-1``,
    ``G(z) = (G1 + G0 / z) z^-lags``: the closed loop's resolvent, analytic on the unit
    circle when the nominal loop is stable (an integrator's pole at ``z = 1`` cancels).
    On ``|z - z_c| <= delta``, ``||C^-1(z) - C^-1(z_c)|| <= delta l`` with
    ``l = 1 + ||K|| (lags ||G1|| + (lags + 1) ||G0||)``, so
    ``||C(z)|| <= c / (1 - delta l c)`` and ``||C(z) - C(z_c)|| <= delta l c^2 / (1 - delta l c)``.
    """

    def __init__(self, A, B, K, L: float, h: float):
        A, B, K = (np.asarray(x, dtype=float) for x in (A, B, K))
        n, m = B.shape
        self.n, self.m, self.B, self.K, self.h = n, m, B, K, h
        self.lags = int(L // h)
        Lp = L - self.lags * h
        aug = np.zeros((n + m, n + m))
        aug[:n, :n], aug[:n, n:] = A, B

        def top(s: float) -> NDArray[np.float64]:
            return scipy.linalg.expm(aug * s)[:n]

        Eh, Er, Ep = top(h), top(h - Lp), top(Lp)
        # x_{k+1} = Phi x_k + G1 u_{k-l} + G0 u_{k-l-1}
        self.Phi, self.G1, self.G0 = Eh[:, :n], Er[:, n:], Er[:, :n] @ Ep[:, n:]
        nA = float(np.linalg.norm(A, 2))
        panels = int(min(MAX_PANELS, max(1, math.ceil(h * nA))))
        x, g = np.polynomial.legendre.leggauss(PANEL_NODES)
        width = h / panels
        offsets = (x + 1) * width / 2
        step, local = scipy.linalg.expm(A * width), np.array([scipy.linalg.expm(A * o) for o in offsets])
        centre = scipy.linalg.expm(A * width / 2)
        E, start, centres = [], np.eye(n), 0.0
        for _ in range(panels):  # e^{At} at every node: e^{A (panel start)} e^{A offset}
            E.append(start @ local)
            centres += float(np.linalg.norm(start @ centre, 2)) ** 2
            start = start @ step
        self.eB = np.concatenate(E) @ B  # e^{At} B at every node, (panels * PANEL_NODES, n, m)
        self.weights = np.tile(g * width / 2, panels)
        # Gauss-Legendre's proved error on each panel (the integrand is entire in t; Bernstein ellipse _RHO)
        R = width / 2 * (_RHO + 1 / _RHO) / 2
        self.quad = (h * 4 * width * _RHO ** (1 - 2 * PANEL_NODES) / (_RHO - 1) * math.exp(min(2 * nA * R, 700.0))
                     * centres * float(np.linalg.norm(B, "fro")) ** 2)
        self.growth = h * math.exp(min(log_norm(A) * h, 700.0))  # sqrt(h) (int_0^h ||e^{At}||^2)^(1/2) <= this
        self.nK, self.nBF = float(np.linalg.norm(K, 2)), float(np.linalg.norm(B, "fro"))
        g1, g0 = float(np.linalg.norm(self.G1, 2)), float(np.linalg.norm(self.G0, 2))
        self.ell = 1 + self.nK * (self.lags * g1 + (self.lags + 1) * g0)

    def parts(self, omega: float) -> tuple[float, ...]:
        """``S(w)``, the integral's upper bound, ``||C(z)||`` and ``|z - 1|``."""
        n = self.n
        z = np.exp(1j * omega)
        Cinv = z * np.eye(n) - self.Phi + (self.G1 + self.G0 / z) * z ** (-self.lags) @ self.K
        KC = self.K @ np.linalg.inv(Cinv)
        q = np.einsum("in,tnj->tij", KC, self.eB, optimize=True)
        integral = self.h * float(np.sum(self.weights * np.sum(np.abs(q) ** 2, axis=(1, 2))))
        c = 1 / float(np.linalg.svd(Cinv, compute_uv=False)[-1])
        upper = integral + self.quad * float(np.linalg.norm(KC, 2)) ** 2
        d1 = abs(z - 1)
        return d1**2 * integral, upper, c, d1

    def bound(self, parts: tuple[float, ...], delta: float) -> float:
        """An upper bound of ``S`` on the arc within `delta` of the frequency of `parts` (class notes)."""
        _, upper, c, d1 = parts
        x = delta * self.ell * c
        if x >= 1:
            return math.inf
        dC = x * c / (1 - x)
        return ((d1 + delta) * (math.sqrt(upper) + self.growth * self.nK * dC * self.nBF)) ** 2
