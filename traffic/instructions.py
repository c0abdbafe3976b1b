"""Instructions a driver can read: rounded to a quantum, and the band every held run ends in.

A driver reads "+0.5 m/s^2" or "slow by 1 m/s", not a real number: the held
instruction is ``u_k = Q round(-K x_k / Q)``, the computed one plus an error
``|e_k| <= Q / 2`` in each channel, held with it. Convergence to the
equilibrium is lost (the runs chatter between levels), so what is certified
is the band every run ends in: with ``e`` a bounded disturbance through the
input matrix ``B`` (:mod:`sampledata.safety`'s disturbance argument, on the
lifted certificate of every hold pattern up to ``delta``), the level set
``{x^T P x <= r^2}`` with ``r = (2 / a) sum_j beta_j Q / 2`` is never left once
entered, and ``|x|_P`` falls towards it geometrically in time from anywhere
(``|x_(k+1)|_P - r <= sqrt(1 - a h_k) (|x_k|_P - r)``, and between updates the
same with the time since the update). The band of an output ``g^T x`` is
``r sqrt(g^T P^-1 g)``: :func:`rounded_band` reports the largest over the
vehicles of the speed and the spacing deviation.

Beside it, the exact worst case for *periodic* holds of ``delta`` at the
updates: ``x_k = sum_j Phi^j Gamma e_(k-1-j)`` with every ``|e| <= Q / 2``, so
the largest ``|g^T x_k|`` over all rounding errors is
``Q / 2 sum_j ||g^T Phi^j Gamma||_1`` (summed until the terms vanish). No
run with periodic holds ends outside it at an update, and the certified band
cannot be below it.

What it covers: the linearised held loop of drivers who react continuously,
every pattern of holds up to ``delta``; the band is an ellipsoid's shadow
and so conservative (on the Sugiyama ring, about twenty times the runs'
band: ``tests/test_instructions.py`` measures both).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.results import Result
from sampledata.validation import as_positive

from .road import Road
from .safety import gain_and_loop, paper_box, safe_polytope
from .simulate import S_D

__all__ = ["RoundedBand", "rounded_band"]


@dataclass(frozen=True, repr=False)
class RoundedBand(Result):
    """The band every held run with rounded instructions ends in (:func:`rounded_band`).

    Attributes
    ----------
    delta : float
        Longest hold (s).
    quantum : float
        The instructions' step (m/s^2 for acceleration guidance, m/s for velocity guidance).
    certified : bool
    dv, ds : float
        The largest eventual speed (m/s) and spacing (m) deviation of any
        vehicle from its equilibrium; inf when not certified.
    level : float
        ``r^2``: the set ``x^T P x <= level`` that every run enters and never leaves.
    inside_safe : bool
        Whether that set lies inside the safe set of the same ``P``
        (spacings above the safe distance, speeds in ``[0, v_max]``).
    periodic_dv, periodic_ds : float
        The exact worst case for periodic holds of `delta`, at the updates (module notes).
    safe : SafeSet
        The certificate's set, with ``B`` as its disturbance (its ``gains`` give the level).
    seconds : float
    """

    delta: float
    quantum: float
    certified: bool
    dv: float
    ds: float
    level: float
    inside_safe: bool
    periodic_dv: float
    periodic_ds: float
    safe: sd.SafeSet = field(repr=False)
    seconds: float = 0.0

    def summary(self) -> str:
        """The band and what it covers.

        Returns
        -------
        str
        """
        head = f"RoundedBand for instructions rounded to {self.quantum:g}, every hold pattern up to {self.delta:g} s"
        if not self.certified:
            return f"{head}: {self.safe.status.message}"
        inside = "inside" if self.inside_safe else "not inside"
        return (f"{head}: every run ends within |dv| <= {self.dv:.3g} m/s and |ds| <= {self.ds:.3g} m of "
                f"equilibrium (x'Px <= {self.level:.4g}, {inside} the certified safe set; {self.seconds:.1f} s); "
                f"periodic holds, exactly: |dv| <= {self.periodic_dv:.3g} m/s, |ds| <= {self.periodic_ds:.3g} m at "
                "the updates\n"
                "  claim: for the linearised held loop, every sequence of holds up to delta, the rounding error a "
                "disturbance of at most half the quantum in each channel")


def _extents(road: Road, P: NDArray[np.float64], level: float) -> tuple[float, float]:
    """The largest |v_i - v*| and |s_i - s*_i| on ``x^T P x <= level`` (analysis coordinates)."""
    T = road.T
    inv = np.linalg.inv(P)
    spread = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", T, inv, T), 0.0) * level)
    return float(spread[1::2].max()), float(spread[0::2].max())


def _periodic(road: Road, sys: sd.SampledDataSystem, delta: float, quantum: float) -> tuple[float, float]:
    """The exact worst |v_i - v*| and |s_i - s*_i| at the updates of periodic holds (module notes)."""
    lifted = sys.lifted(delta)
    Phi, G = np.asarray(lifted.A), np.asarray(lifted.B)
    T = road.T
    rows = T.copy()
    total = np.zeros(T.shape[0])
    for _ in range(100_000):  # a budget: the terms fall like rho(Phi)^j
        term = np.abs(rows @ G).sum(axis=1)
        total += term
        if term.max() <= 1e-12 * max(total.max(), 1e-300):
            break
        rows = rows @ Phi
    else:
        return math.inf, math.inf
    band = quantum / 2 * total
    return float(band[1::2].max()), float(band[0::2].max())


def rounded_band(road: Road, K: ArrayLike | None, delta: float, quantum: float, *, s_d: float = S_D,
                 grid_size: int = 10) -> RoundedBand:
    """The band every run ends in when each instruction is rounded to a multiple of `quantum` (module notes).

    Parameters
    ----------
    road : RingRoad or OpenRoad
    K : array_like, shape (ninputs, 2n), or None
        Full-coordinate gain (None: the road's H2 controller).
    delta : float
        Longest hold (s).
    quantum : float
        The instructions' step, > 0.
    s_d : float, optional
        Safe distance of the safe set the band is compared with (m).
    grid_size : int, optional
        Holds of the SDP that proposes ``P`` (:func:`sampledata.largest_safe_set`).

    Returns
    -------
    RoundedBand
    """
    delta = as_positive(delta, "delta")
    quantum = as_positive(quantum, "quantum")
    begin = time.perf_counter()
    _, sys = gain_and_loop(road, K)
    H, b = safe_polytope(road, s_d)
    M, a = paper_box(road)
    # shaped like the paper's perturbation, the disturbance's push on it proved (the decay rates tried)
    safe = sd.largest_safe_set(sys, H, b, delta, shape=M @ np.diag(a * a) @ M.T, grid_size=grid_size,
                               disturbance=sys.B)
    level = safe.reach(quantum / 2) if safe.certified else math.inf
    pdv, pds = _periodic(road, sys, delta, quantum)
    if not (safe.certified and safe.P is not None and math.isfinite(level)):
        return RoundedBand(delta, quantum, False, math.inf, math.inf, math.inf, False, pdv, pds, safe,
                           time.perf_counter() - begin)
    dv, ds = _extents(road, safe.P, level)
    return RoundedBand(delta, quantum, True, dv, ds, level, level <= safe.level, pdv, pds, safe,
                       time.perf_counter() - begin)
