"""The open road's head vehicle and the wave its brake sends down the platoon."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError
from sampledata.validation import as_positive

if TYPE_CHECKING:
    from .simulate import Simulation

__all__ = ["HeadBrake", "head_profile", "wave_amplification"]


@dataclass(frozen=True)
class HeadBrake:
    """The head vehicle of an open road brakes and recovers: ``v0(t) = v* - depth (1 - cos(2 pi tau)) / 2``.

    With ``tau = (t - start) / duration`` in ``[0, 1]`` (``v0 = v*`` outside):
    a smooth dip of `depth` m/s lasting `duration` s.

    Attributes
    ----------
    depth : float
        Largest velocity drop (m/s), >= 0 and at most ``v*``.
    duration : float
        Length of the event (s), > 0.
    start : float
        When it begins (s), >= 0.
    """

    depth: float = 2.0
    duration: float = 10.0
    start: float = 5.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth", as_positive(self.depth, "depth", allow_zero=True))
        object.__setattr__(self, "duration", as_positive(self.duration, "duration"))
        object.__setattr__(self, "start", as_positive(self.start, "start", allow_zero=True))

    def velocity(self, t: ArrayLike, v_star: float) -> NDArray[np.float64]:
        """The head's velocity at times `t`.

        Parameters
        ----------
        t : array_like
            Times (s).
        v_star : float
            Equilibrium velocity (m/s).

        Returns
        -------
        ndarray
        """
        tau = (np.asarray(t, dtype=float) - self.start) / self.duration
        dip = np.where((tau >= 0) & (tau <= 1), (1 - np.cos(2 * np.pi * tau)) / 2, 0.0)
        return v_star - self.depth * dip


def head_profile(head, t: NDArray[np.float64], v_star: float) -> NDArray[np.float64]:
    """The head's velocity at every time of `t`, validated.

    Parameters
    ----------
    head : HeadBrake, callable or None
        None: ``HeadBrake()``; a callable maps times (s) to velocities (m/s).
    t : ndarray
        Times (s).
    v_star : float
        Equilibrium velocity (m/s).

    Returns
    -------
    ndarray, shape of `t`
    """
    if head is None:
        head = HeadBrake()
    if isinstance(head, HeadBrake):
        if head.depth > v_star:
            raise InvalidValueError(f"head brake depth {head.depth:g} m/s exceeds v* = {v_star:g} m/s")
        return head.velocity(t, v_star)
    if not callable(head):
        raise InvalidValueError(f"head must be a HeadBrake or a function of time; got {type(head).__name__}")
    v = np.asarray(head(t))
    if v.shape != t.shape or not np.issubdtype(v.dtype, np.number) or np.iscomplexobj(v):
        raise InvalidValueError(f"head(t) must return real velocities of shape {t.shape}; got {v.shape}, {v.dtype}")
    v = v.astype(float)
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise InvalidValueError("head(t) must be finite and >= 0 at every time step")
    return v


def wave_amplification(sim: Simulation, vehicle: int | None = None) -> tuple[float, float]:
    """How much the head's velocity perturbation grows down an open-road platoon.

    Parameters
    ----------
    sim : Simulation
        Of an :class:`OpenRoad`, recorded (finely: peaks are read off the record).
    vehicle : int, optional
        Vehicle 1..n (default the tail, n).

    Returns
    -------
    peak, l2 : float
        ``max |v_i - v*| / max |v_0 - v*|`` and the ratio of the L2 norms
        (trapezoidal rule on the record), worst over the trajectories.
    """
    if sim.head_velocity is None:
        raise InvalidValueError("wave_amplification needs an open-road simulation (a head vehicle)")
    if sim.times.size < 2:
        raise InvalidValueError("wave_amplification needs a recorded simulation (record_every)")
    n = sim.velocities.shape[2]
    i = n if vehicle is None else int(vehicle)
    if not 1 <= i <= n:
        raise InvalidValueError(f"vehicle must be in 1..{n}; got {vehicle!r}")
    v_star = sim.equilibrium[1]
    d0 = sim.head_velocity - v_star
    di = sim.velocities[:, :, i - 1] - v_star
    peak0, l20 = np.abs(d0).max(), np.sqrt(np.trapezoid(d0**2, sim.times))
    if peak0 == 0:
        raise InvalidValueError("the head's velocity never leaves v*: no wave to amplify")
    peak = np.nanmax(np.abs(di), axis=1).max() / peak0
    l2 = np.sqrt(np.trapezoid(np.nan_to_num(di) ** 2, sim.times, axis=1)).max() / l20
    return float(peak), float(l2)
