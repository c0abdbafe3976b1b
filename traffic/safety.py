"""Safe and stable roads: perturbations from which no held trajectory of the linear loop leaves the safe states.

The safe states of a road (:func:`safe_polytope`): every spacing above the
safe distance ``s_d`` (the simulator's 0.5 m), every velocity in
``[0, v_max]``, optionally the emergency brake untriggered, as a polytope ``H z <= b`` of the analysis coordinates. A
lifted certificate chosen for it (:func:`sampledata.largest_safe_set`) gives a
level set that the linear held loop never leaves, at any time, for any
pattern of holds up to ``delta``: no trajectory from it reaches the safe
distance.

The paper perturbs positions and velocities uniformly, ``|dp_i| <= 7.5 m``,
``|dv_i| <= 4.5 m/s`` (:data:`traffic.simulate.PAPER_PERTURBATION`). A box
``{|p_j| <= a_j}`` lies in ``{p^T G p <= c}`` if ``c`` exceeds either
``(sum_j a_j sqrt(G_jj))^2`` (the triangle inequality on ``|G^(1/2) p|``) or
``N lambda_max(diag(a) G diag(a))`` (the box inside the ball through its
corners); :func:`safe_perturbation` scales the paper's box by the largest
factor either bound proves (sound, conservative). It also gives the largest
perturbation of any shape, the radius of the largest ball of ``(dp, dv)``.

The nonlinear loop (:func:`nonlinear_level`): on a level set each unguided
vehicle's linearisation error is bounded by the extents there of its spacing
(the OVM's and FVDM's, :meth:`traffic.OVM.curvature`) or of its spacing, own
and leader's velocities (the IDM's, an interval enclosure of its gradient:
:meth:`traffic.IDM.remainder_bound`), so it is a bounded disturbance through
:func:`remainder_columns` as long as the state stays in the set, and
:mod:`sampledata.safety`'s disturbance argument proves a smaller level
invariant for the nonlinear loop. On the open road the head vehicle's
velocity error is one more bounded disturbance: :func:`braking_depth`.

What it covers: the linearised OVM held loop, and on the smaller levels the
continuous-time nonlinear OVM (no reaction delay, no magnitude error), for
every pattern of holds up to ``delta``; the forward-Euler simulator is
evidence (:mod:`traffic.safety_study`), not part of the proof.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.results import Result
from sampledata.validation import as_positive

from .open_road import OpenRoad
from .ring import RingRoad
from .road import Road
from ._runs import accel_bounds as accel_bounds_of
from .simulate import A_MIN, PAPER_PERTURBATION, S_D

__all__ = ["SafePerturbation", "safe_perturbation", "multirate_safe_perturbation", "safe_polytope", "perturbation_map",
           "paper_box", "remainder_columns",
           "nonlinear_level", "BrakingDepth", "braking_depth"]


def safe_polytope(road: Road, s_d: float = S_D, *, brake: bool = False
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The safe states ``H z <= b`` in the analysis coordinates: spacings above `s_d`, velocities in ``[0, v_max]``.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    s_d : float, optional
        Safe distance (m), below every equilibrium spacing.
    brake : bool, optional
        Also keep the simulator's emergency brake untriggered (it brakes when
        ``v_i > v_l`` and ``v_i^2 - v_l^2 >= 2 |a_min| (s_i - s_d)``): with both
        velocities in ``[0, v_max]`` the linear row
        ``v_i - v_l <= kappa (s_i - s_d)``, ``kappa = 2 |a_min| / (v_max,i + v_max,l)``,
        is sufficient (up to the boundary, where the brake's inequality is not strict).

    Returns
    -------
    H : ndarray, shape (3 n or 4 n, nstates of the analysis plant)
        Per vehicle: ``-s~_i``, ``v~_i``, ``-v~_i`` (and the brake rows after all of them).
    b : ndarray
        ``s_i* - s_d``, ``v_max,i - v*``, ``v*`` (and ``kappa (s_i* - s_d)``).
    """
    s_d = as_positive(s_d, "s_d")
    n = road.n
    _, v_star = road.equilibrium
    if np.any(road.spacings <= s_d):
        raise sd.InvalidValueError(f"s_d={s_d:g} m must be below every equilibrium spacing "
                                   f"(the least is {float(road.spacings.min()):g} m)")
    H = np.zeros((3 * n, 2 * n))
    b = np.zeros(3 * n)
    for i, (driver, s) in enumerate(zip(road.drivers, road.spacings)):
        H[3 * i, 2 * i], b[3 * i] = -1.0, s - s_d
        H[3 * i + 1, 2 * i + 1], b[3 * i + 1] = 1.0, driver.v_max - v_star
        H[3 * i + 2, 2 * i + 1], b[3 * i + 2] = -1.0, v_star
    if brake:
        ring = road.closed
        G = np.zeros((n, 2 * n))
        g = np.zeros(n)
        for i, (driver, s) in enumerate(zip(road.drivers, road.spacings)):
            lead = i - 1 if i > 0 else (n - 1 if ring else None)  # the open road's head is not perturbed
            v_lead = road.drivers[lead].v_max if lead is not None else driver.v_max
            kappa = 2 * abs(A_MIN) / (driver.v_max + v_lead)
            G[i, 2 * i + 1], G[i, 2 * i] = 1.0, -kappa
            if lead is not None:
                G[i, 2 * lead + 1] = -1.0
            g[i] = kappa * (s - s_d)
        H, b = np.vstack([H, G]), np.r_[b, g]
    return H @ road.T, b


def perturbation_map(road: Road) -> NDArray[np.float64]:
    """The analysis state of a perturbation ``(dp_1, dv_1, ..., dp_n, dv_n)`` of positions (m) and velocities (m/s).

    Parameters
    ----------
    road : RingRoad or OpenRoad

    Returns
    -------
    ndarray, shape (nstates of the analysis plant, 2 n)
        ``s~_i = dp_(i-1) - dp_i`` (vehicle 1 follows vehicle n on the ring,
        the unperturbed head on the open road), ``v~_i = dv_i``.
    """
    n = road.n
    M = np.zeros((2 * n, 2 * n))
    for i in range(n):
        M[2 * i, 2 * i] = -1.0
        if i > 0:
            M[2 * i, 2 * i - 2] = 1.0
        elif road.closed:
            M[0, 2 * n - 2] = 1.0
        M[2 * i + 1, 2 * i + 1] = 1.0
    return road.S @ M


@dataclass(frozen=True, repr=False)
class SafePerturbation(Result):
    """The perturbations certified safe and stable for every hold pattern up to `delta` (:func:`safe_perturbation`).

    Attributes
    ----------
    delta : float
        Longest hold (s).
    certified : bool
    paper_scale : float
        Every perturbation with ``|dp_i| <= paper_scale * 7.5 m`` and
        ``|dv_i| <= paper_scale * 4.5 m/s`` is certified (0 when not certified).
    radius : float
        Every perturbation with ``|(dp, dv)| <= radius`` is certified (m and m/s together).
    binding : str
        What the set touches first: ``"spacing i"``, ``"v_max i"``, ``"stop i"`` or ``"brake i"``.
    safe : SafeSet
        The certified set in the analysis coordinates, with its certificate.
    seconds : float
    nonlinear_scale, nonlinear_radius : float
        The same for the nonlinear OVM (:func:`nonlinear_level`; 0 when not asked or not proved).
    nonlinear : SafeSet or None
        The set whose smaller level the nonlinear claim uses, with the
        remainder's columns as its disturbance.
    """

    delta: float
    certified: bool
    paper_scale: float
    radius: float
    binding: str
    safe: sd.SafeSet | sd.MultirateSafeSet = field(repr=False)
    seconds: float = 0.0
    nonlinear_scale: float = 0.0
    nonlinear_radius: float = 0.0
    nonlinear: sd.SafeSet | None = field(default=None, repr=False)

    def summary(self) -> str:
        """The certified sizes and what they cover.

        Returns
        -------
        str
        """
        head = f"SafePerturbation for every hold pattern up to {self.delta:g} s"
        if not self.certified:
            return f"{head}: {self.safe.status.message}"
        ds, dv = PAPER_PERTURBATION
        if isinstance(self.safe, sd.MultirateSafeSet):
            return (f"{head}: the paper's box x {self.paper_scale:.4g} (|dp| <= {self.paper_scale * ds:.3g} m, "
                    f"|dv| <= {self.paper_scale * dv:.3g} m/s; any shape |(dp, dv)| <= {self.radius:.3g}), "
                    f"binding {self.binding} ({self.seconds:.1f} s)\n"
                    "  claim: from such a perturbation, every driver and the instruction deciding at 0, no spacing "
                    "reaches the safe distance and every velocity stays in [0, v_max] at every time of the grid, "
                    "for the linearised loop of drivers who decide every action step, every pattern of the "
                    "instruction's gaps and every offset of the drivers' clock the certificate covers")
        nonlinear = ("nonlinear OVM not asked" if self.nonlinear is None else
                     f"nonlinear OVM: the box x {self.nonlinear_scale:.4g} (|(dp, dv)| <= {self.nonlinear_radius:.3g})")
        return (f"{head}: the paper's box x {self.paper_scale:.4g} (|dp| <= {self.paper_scale * ds:.3g} m, "
                f"|dv| <= {self.paper_scale * dv:.3g} m/s; any shape |(dp, dv)| <= {self.radius:.3g}), "
                f"binding {self.binding}; {nonlinear} ({self.seconds:.1f} s)\n"
                f"  claim: from such a perturbation no spacing reaches the safe distance and every velocity stays in "
                f"[0, v_max] (and the brake rows, if asked, keep the emergency brake off) at every time, for the "
                f"linearised held loop and, on the nonlinear scale, the continuous-time nonlinear OVM")


def paper_box(road: Road) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The paper's perturbation box of a road: ``(M, a)``, ``x = M p`` for ``|p_j| <= a_j``.

    Parameters
    ----------
    road : Road

    Returns
    -------
    M : ndarray, shape (nstates of the analysis, 2n)
        :func:`perturbation_map`.
    a : ndarray, shape (2n,)
        The half-widths ``(dp, dv)`` of :data:`traffic.simulate.PAPER_PERTURBATION`, vehicle by vehicle.
    """
    return perturbation_map(road), np.tile(np.asarray(PAPER_PERTURBATION, dtype=float), road.n)


def _box_bound(G: NDArray[np.float64], a: NDArray[np.float64]) -> float:
    """An upper bound of ``max p^T G p`` over ``|p_j| <= a_j`` (module notes)."""
    triangle = float(np.sum(a * np.sqrt(np.maximum(np.diag(G), 0.0)))) ** 2
    ball = len(a) * float(np.linalg.eigvalsh(a[:, None] * G * a[None, :])[-1])
    return min(triangle, ball)


def remainder_columns(road: Road) -> tuple[NDArray[np.float64], list[int]]:
    """Where the linearisation error enters: each unguided vehicle's velocity, times its model's remainder scale.

    For the optimal-velocity form ``r (V(s) - v) + g (v_lead - v)`` (the OVM,
    the FVDM) only ``V`` is nonlinear and the scale is ``r``
    (:attr:`~traffic.car_following.CarFollowingModel.remainder_scale`); the
    IDM's remainder, in all three arguments, enters as it is.

    Parameters
    ----------
    road : RingRoad or OpenRoad

    Returns
    -------
    Bw : ndarray, shape (nstates of the analysis plant, number of unguided vehicles)
    vehicles : list of int
        Their indices (0-based). A guided vehicle's acceleration is linear in
        its instruction (either guidance), so it has no remainder.
    """
    vehicles = [i for i in range(road.n) if i + 1 not in road.guided]
    B = np.zeros((2 * road.n, len(vehicles)))
    for j, i in enumerate(vehicles):
        B[2 * i + 1, j] = road.drivers[i].remainder_scale
    return road.S @ B, vehicles


def _remainders(road: Road, safe: sd.SafeSet) -> Callable[[float], NDArray[np.float64]]:
    """``c -> `` the bounds of each unguided vehicle's remainder on ``x'Px <= c`` (its model's remainder_bound).

    On the set each error ``t^T x`` is at most ``sqrt(c t^T P^-1 t)``: the
    spacing's, the own velocity's and the leader's (on the open road vehicle
    1's leader is the head, whose velocity is not a state: its radius is
    infinite, so only a model linear in it, the optimal-velocity form, is bounded there).
    """
    _, vehicles = remainder_columns(road)
    assert safe.P is not None
    P, n = safe.P, road.n

    def extents(rows: list[int | None]) -> NDArray[np.float64]:
        out = np.full(len(rows), np.inf)
        known = [k for k, r in enumerate(rows) if r is not None]
        T = road.T[[int(r) for r in rows if r is not None]]
        out[known] = np.einsum("ij,ji->i", T, np.linalg.solve(P, T.T))
        return out

    spacing = extents([2 * i for i in vehicles])
    own = extents([2 * i + 1 for i in vehicles])
    lead = extents([2 * ((i - 1) % n) + 1 if (i > 0 or road.closed) else None for i in vehicles])
    drivers = [road.drivers[i] for i in vehicles]
    centres = road.spacings[vehicles]

    def bounds(c: float) -> NDArray[np.float64]:
        radii = np.sqrt(c * np.stack([spacing, own, lead], axis=1))
        return np.array([d.remainder_bound(s, tuple(r)) for d, s, r in zip(drivers, centres, radii)])

    return bounds


def nonlinear_level(road: Road, safe: sd.SafeSet) -> float:
    """The largest level of a safe set that the nonlinear OVM loop never leaves.

    On ``E_c = {x^T P x <= c}`` each unguided vehicle's spacing error is at
    most ``R_i = sqrt(c s_i^T P^-1 s_i)``, so its linearisation error
    ``r_i = V(s*_i + e) - V(s*_i) - V'(s*_i) e`` is at most
    ``w_i(c) = V_i''max R_i^2 / 2`` (:meth:`traffic.OVM.curvature` on
    ``[s*_i - R_i, s*_i + R_i]``), entering through ``alpha_i`` on its velocity
    (:func:`remainder_columns`). By :mod:`sampledata.safety`'s disturbance
    argument ``E_c`` is never left while ``sum_i g_i w_i(c) <= sqrt(c)``
    (``g`` the set's proved gains of those columns); inside the safe polytope
    the simulator's other nonlinearities (the speed clip, and with the brake
    rows the emergency brake) do not act.

    Parameters
    ----------
    road : RingRoad or OpenRoad
    safe : SafeSet
        Certified, with :func:`remainder_columns` as its disturbance's first columns.

    Returns
    -------
    float
        The largest such ``c`` up to ``safe.level`` (bisection, to 1e-6
        relative); 0 when none is proved.
    """
    Bw, vehicles = remainder_columns(road)
    if not safe.certified or safe.P is None or safe.disturbance is None or safe.w_max <= 0:
        return 0.0
    if safe.disturbance.shape[1] < len(vehicles) or not np.array_equal(safe.disturbance[:, :len(vehicles)], Bw):
        raise sd.InvalidValueError("safe must have remainder_columns(road) as its disturbance's first columns")
    gains, bounds = safe.gains[:len(vehicles)], _remainders(road, safe)

    def holds(c: float) -> bool:
        return float(gains @ bounds(c)) <= math.sqrt(c)

    hi = safe.level
    if holds(hi):
        return hi
    lo = 0.0
    # sum g_i w_i(c) / sqrt(c) grows with c: bisect on the log scale down to where it holds
    for _ in range(200):
        mid = hi / 2 if lo == 0 else math.sqrt(lo * hi)
        if holds(mid):
            lo = mid
        else:
            hi = mid
        if lo > 0 and hi / lo < 1 + 1e-6 or hi < 1e-300:
            break
    return lo


def gain_and_loop(road: Road, K: ArrayLike | None) -> tuple[NDArray[np.float64], sd.SampledDataSystem]:
    """The validated full-coordinate gain and its held loop.

    Parameters
    ----------
    road : Road
    K : array_like, shape (ninputs, 2n), or None
        None: the road's H2 controller.

    Returns
    -------
    K : ndarray, shape (ninputs, 2n)
    sys : sampledata.SampledDataSystem
    """
    Kf = road.h2_controller() if K is None else road.check_gain(K)
    return Kf, road.sampled_data(Kf)


def safe_perturbation(
    road: Road | None = None,
    K: ArrayLike | None = None,
    delta: float = 1.0,
    *,
    s_d: float = S_D,
    brake: bool = False,
    shape: str = "paper",
    grid_size: int = 10,
    nonlinear: bool = False,
    accel_bounds: tuple[float, float] | None = None,
) -> SafePerturbation:
    """The largest perturbations of a guided road certified collision-free and stable for every hold up to `delta`.

    Parameters
    ----------
    road : RingRoad or OpenRoad, optional
        Default: Table I's ring.
    K : array_like, shape (ninputs, 2n), optional
        Full-coordinate gain (default: the paper's H2 controller).
    delta : float
        Longest hold (s).
    s_d : float, optional
        Safe distance (m).
    brake : bool, optional
        Also keep the emergency brake untriggered (:func:`safe_polytope`).
    shape : {"paper", "ball"}, optional
        Which set the certificate is chosen to make large: the paper's
        perturbation (an ellipsoid of its shape) or a ball of ``(dp, dv)``.
    grid_size : int, optional
        Holds of the SDP (:func:`sampledata.largest_safe_set`).
    nonlinear : bool, optional
        Also certify the nonlinear OVM (:func:`nonlinear_level`), on a second
        certificate chosen with the remainder as a disturbance (the decay
        rates of :func:`sampledata.largest_safe_set` tried, the largest
        nonlinear level kept); three more SDPs.
    accel_bounds : (float, float), optional
        Comfortable accelerations ``(lo, hi)`` (m/s^2, ``lo < 0 < hi``) the
        instructions are saturated to: the set is also kept inside
        ``|u| <= min(-lo, hi)`` at every update, so from it the saturation
        never acts and the saturated loop is the linear one (a region of
        attraction of the saturated guidance, collision-free as the rest).

    Returns
    -------
    SafePerturbation
    """
    road = road or RingRoad()
    delta = as_positive(delta, "delta")
    if shape not in ("paper", "ball"):
        raise sd.InvalidValueError(f"shape must be 'paper' or 'ball'; got {shape!r}")
    begin = time.perf_counter()
    _, sys = gain_and_loop(road, K)
    H, b = safe_polytope(road, s_d, brake=brake)
    M, a = paper_box(road)
    W = M @ np.diag(a * a) @ M.T if shape == "paper" else M @ M.T
    lo, hi = accel_bounds_of(accel_bounds, road.guidance)
    bounds = None if accel_bounds is None else np.full(road.ninputs, min(-lo, hi))
    safe = sd.largest_safe_set(sys, H, b, delta, shape=W, grid_size=grid_size, input_bounds=bounds)
    if not safe.certified or safe.P is None:
        return SafePerturbation(delta, False, 0.0, 0.0, "", safe, time.perf_counter() - begin)
    scale, radius = _measures(M, a, safe.P, safe.level)
    vehicle, kind = divmod(safe.binding, 3)
    binding = (f"{('spacing', 'v_max', 'stop')[kind]} {vehicle + 1}" if safe.binding < 3 * road.n
               else f"brake {safe.binding - 3 * road.n + 1}" if safe.binding < H.shape[0]
               else f"accel bound {safe.binding - H.shape[0] + 1}")
    nl_scale = nl_radius = 0.0
    chosen = None
    if nonlinear:
        def nonlinear_measures(got: sd.SafeSet) -> tuple[float, float]:
            if got.P is None:
                return 0.0, 0.0
            return _measures(M, a, got.P, nonlinear_level(road, got))

        chosen = sd.largest_safe_set(sys, H, b, delta, shape=W, grid_size=grid_size, input_bounds=bounds,
                                     disturbance=remainder_columns(road)[0], rounds=1, key=nonlinear_measures)
        nl_scale, nl_radius = nonlinear_measures(chosen)
    return SafePerturbation(delta, True, scale, radius, binding, safe, time.perf_counter() - begin, nl_scale,
                            nl_radius, chosen)


def multirate_safe_perturbation(road: Road, K: ArrayLike | None, delta: float, *, s_d: float = S_D,
                                brake: bool = False, step: float = 0.1) -> SafePerturbation:
    """The largest perturbations certified safe for drivers who decide every ``road.action_step`` s.

    The certificate of every pattern of the instruction's gaps from the
    action step to `delta` and every offset of the drivers' clock
    (:func:`sampledata.multirate_certificate`, on the grid `step`) and its
    level set whose trajectories keep every spacing above `s_d` and every
    velocity in ``[0, v_max]`` (and, with `brake`, the emergency brake off) at
    every grid time (:func:`sampledata.multirate_safe_level`); a start at
    which every driver and the instruction decide (time 0) is in it when its
    plant state is.

    Parameters
    ----------
    road : RingRoad or OpenRoad
        With an ``action_step``, a multiple of `step`.
    K : array_like, shape (ninputs, 2n), or None
        Full-coordinate gain (None: the road's H2 controller).
    delta : float
        Longest gap of the instruction (s), a multiple of `step`.
    s_d : float, optional
    brake : bool, optional
    step : float, optional
        The grid (s): SUMO's step by default.

    Returns
    -------
    SafePerturbation
        Its ``safe`` is the :class:`sampledata.MultirateSafeSet`; no nonlinear claim.
    """
    if road.action_step is None:
        raise sd.InvalidValueError("the road's drivers react continuously (action_step is None): use "
                                   "safe_perturbation")
    delta = as_positive(delta, "delta")
    begin = time.perf_counter()
    Kf = road.h2_controller() if K is None else road.check_gain(K)
    loop = road.multirate_loop(Kf, step, step=step)
    H, b = safe_polytope(road, s_d, brake=brake)
    safe = sd.multirate_safe_level(loop, sd.multirate_certificate(loop, delta), H, b)
    if not safe.certified or safe.start is None:
        return SafePerturbation(delta, False, 0.0, 0.0, "", safe, time.perf_counter() - begin)
    scale, radius = _measures(*paper_box(road), safe.start, safe.level)
    vehicle, kind = divmod(safe.binding, 3)
    binding = (f"{('spacing', 'v_max', 'stop')[kind]} {vehicle + 1}" if safe.binding < 3 * road.n
               else f"brake {safe.binding - 3 * road.n + 1}")
    return SafePerturbation(delta, True, scale, radius, binding, safe, time.perf_counter() - begin)


def _measures(M: NDArray[np.float64], a: NDArray[np.float64], P: NDArray[np.float64],
              level: float) -> tuple[float, float]:
    """The paper box's certified scale and the largest ball of ``(dp, dv)`` in ``{x'Px <= level}``."""
    G = M.T @ P @ M
    return math.sqrt(level / _box_bound(G, a)), math.sqrt(level / float(np.linalg.eigvalsh(G)[-1]))


@dataclass(frozen=True, repr=False)
class BrakingDepth(Result):
    """The largest head-vehicle velocity drop certified collision-free on an open road (:func:`braking_depth`).

    Attributes
    ----------
    delta : float
        Longest hold (s).
    guided : tuple of int
    certified : bool
    depth : float
        Every head velocity with ``|v_0(t) - v*| <= depth`` at all times
        (m/s; a :class:`~traffic.HeadBrake` of this depth among them), from
        equilibrium: no spacing reaches the safe distance, for the linear
        loop and every hold pattern up to `delta`.
    nonlinear_depth : float
        The same for the nonlinear OVM (the remainder bounded as in :func:`nonlinear_level`; 0 when not proved).
    safe : SafeSet
        The certificate, its disturbance the head's column then the remainder's.
    seconds : float
    """

    delta: float
    guided: tuple[int, ...]
    certified: bool
    depth: float
    nonlinear_depth: float
    safe: sd.SafeSet = field(repr=False)
    seconds: float = 0.0

    def summary(self) -> str:
        """The certified depths and what they cover.

        Returns
        -------
        str
        """
        head = f"BrakingDepth, guided {','.join(map(str, self.guided))}, every hold pattern up to {self.delta:g} s"
        if not self.certified:
            why = (self.safe.status.message if not self.safe.certified
                   else "not certified: the head's push on x'Px was not proved")
            return f"{head}: {why}"
        return (f"{head}: {self.depth:.4g} m/s (linear loop), {self.nonlinear_depth:.4g} m/s (nonlinear OVM) "
                f"({self.seconds:.1f} s)\n"
                f"  claim: from equilibrium, for every head velocity within that of v* at all times (a HeadBrake of "
                f"that depth among them), no spacing reaches the safe distance and every velocity stays in "
                f"[0, v_max]")


def braking_depth(
    road: OpenRoad,
    K: ArrayLike | None = None,
    delta: float = 1.0,
    *,
    s_d: float = S_D,
    brake: bool = False,
    grid_size: int = 10,
) -> BrakingDepth:
    """The largest head-vehicle braking depth certified collision-free for every hold pattern up to `delta`.

    The head's velocity error ``v~0`` is a disturbance of the open road's
    plant (``plant(disturbance=True)``). A certificate with the safe level
    ``c`` and the gains ``g_0`` (head) and ``g_i`` (remainders) of
    :mod:`sampledata.safety` proves: from equilibrium, with
    ``|v~0(t)| <= D``, the state stays in ``{x'Px <= c}`` when ``g_0 D <= sqrt(c)``
    (linear loop), and when ``g_0 D + sum_i g_i w_i(c') <= sqrt(c')`` for some
    ``c' <= c`` (nonlinear OVM; the best ``c'`` on a grid of 400). The
    certificate is chosen among the decay rates of :func:`sampledata.largest_safe_set`
    for the largest linear depth.

    Parameters
    ----------
    road : OpenRoad
    K : array_like, shape (ninputs, 2n), optional
        Full-coordinate gain (default: the paper's H2 controller).
    delta : float
        Longest hold (s).
    s_d : float, optional
        Safe distance (m).
    brake : bool, optional
        Also keep the emergency brake untriggered (:func:`safe_polytope`).
    grid_size : int, optional

    Returns
    -------
    BrakingDepth
    """
    if not isinstance(road, OpenRoad):  # its plant has the head's disturbance
        raise sd.InvalidValueError(f"road must be an OpenRoad (a head vehicle to brake); got {type(road).__name__}")
    delta = as_positive(delta, "delta")
    begin = time.perf_counter()
    _, sys = gain_and_loop(road, K)
    H, b = safe_polytope(road, s_d, brake=brake)
    head = road.plant(disturbance=True).B[:, -1:]
    Bw, _ = remainder_columns(road)
    best = sd.largest_safe_set(sys, H, b, delta, grid_size=grid_size, disturbance=np.hstack([Bw, head]), rounds=1,
                               key=_depth)
    if not best.certified or best.w_max <= 0:
        return BrakingDepth(delta, road.guided, False, 0.0, 0.0, best, time.perf_counter() - begin)
    g0 = float(best.gains[-1])
    c_grid = best.level * np.logspace(-12, 0, 400)
    bounds = _remainders(road, best)
    slack = max(math.sqrt(c) - float(best.gains[:-1] @ bounds(c)) for c in c_grid)
    return BrakingDepth(delta, road.guided, True, _depth(best), max(0.0, slack) / g0, best,
                        time.perf_counter() - begin)


def _depth(safe: sd.SafeSet) -> float:
    """The head's certified depth: its gain, the last, against the safe level (0 when not proved)."""
    return math.sqrt(safe.level) / float(safe.gains[-1]) if safe.w_max > 0 else 0.0
