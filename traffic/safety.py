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

What it covers: the linearised OVM held loop; the nonlinear model is not
covered (its remainder is not bounded here).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.validation import as_positive

from .ring import RingRoad
from .road import Road
from .simulate import A_MIN, PAPER_PERTURBATION, S_D

__all__ = ["SafePerturbation", "safe_perturbation", "safe_polytope", "perturbation_map"]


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
        ring = isinstance(road, RingRoad)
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
        elif isinstance(road, RingRoad):
            M[0, 2 * n - 2] = 1.0
        M[2 * i + 1, 2 * i + 1] = 1.0
    return road.S @ M


@dataclass(frozen=True)
class SafePerturbation:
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
    """

    delta: float
    certified: bool
    paper_scale: float
    radius: float
    binding: str
    safe: sd.SafeSet = field(repr=False)
    seconds: float = 0.0


def _box_bound(G: NDArray[np.float64], a: NDArray[np.float64]) -> float:
    """An upper bound of ``max p^T G p`` over ``|p_j| <= a_j`` (module notes)."""
    triangle = float(np.sum(a * np.sqrt(np.maximum(np.diag(G), 0.0)))) ** 2
    ball = len(a) * float(np.linalg.eigvalsh(a[:, None] * G * a[None, :])[-1])
    return min(triangle, ball)


def safe_perturbation(
    road: Road | None = None,
    K: ArrayLike | None = None,
    delta: float = 1.0,
    *,
    s_d: float = S_D,
    brake: bool = False,
    shape: str = "paper",
    grid_size: int = 10,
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

    Returns
    -------
    SafePerturbation
    """
    road = road or RingRoad()
    delta = as_positive(delta, "delta")
    if shape not in ("paper", "ball"):
        raise sd.InvalidValueError(f"shape must be 'paper' or 'ball'; got {shape!r}")
    start = time.perf_counter()
    Kf = road.h2_controller() if K is None else road.check_gain(K)
    sys = road.sampled_data(Kf)
    H, b = safe_polytope(road, s_d, brake=brake)
    M = perturbation_map(road)
    a = np.tile(np.asarray(PAPER_PERTURBATION, dtype=float), road.n)
    W = M @ np.diag(a * a) @ M.T if shape == "paper" else M @ M.T
    safe = sd.largest_safe_set(sys, H, b, delta, shape=W, grid_size=grid_size)
    seconds = time.perf_counter() - start
    if not safe.certified or safe.P is None:
        return SafePerturbation(delta, False, 0.0, 0.0, "", safe, seconds)
    G = M.T @ safe.P @ M
    scale = math.sqrt(safe.level / _box_bound(G, a))
    radius = math.sqrt(safe.level / float(np.linalg.eigvalsh(G)[-1]))
    vehicle, kind = divmod(safe.binding, 3)
    binding = (f"{('spacing', 'v_max', 'stop')[kind]} {vehicle + 1}" if safe.binding < 3 * road.n
               else f"brake {safe.binding - 3 * road.n + 1}")
    return SafePerturbation(delta, True, scale, radius, binding, safe, seconds)
