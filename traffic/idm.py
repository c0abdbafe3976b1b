"""The Intelligent Driver Model (Treiber, Hennecke and Helbing 2000): pure maths, no simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError

from ._enclose import Box
from .car_following import CarFollowingModel

__all__ = ["IDM"]


@dataclass(frozen=True)
class IDM(CarFollowingModel):
    """IDM car following: ``a (1 - (v / v0)^delta - (s*(v, v - v_lead) / g)^2)``.

    ``g = s - length`` is the gap to the leader and
    ``s* = s0 + max(0, v T + v (v - v_lead) / (2 sqrt(a b)))`` the desired
    gap. The defaults are Treiber's parameters as Flow uses them for
    Sugiyama's ring (Wu et al. 2017; Treiber and Kesting 2013, Table 11.2):
    on 22 vehicles round 230 m the equilibrium velocity is 3.454 m/s and the
    uncontrolled ring has a mode growing at 0.023 1/s (stop-and-go waves).

    Parameters
    ----------
    v0 : float
        Desired velocity (m/s).
    T : float
        Safe time headway (s).
    a : float
        Maximal acceleration (m/s^2).
    b : float
        Comfortable deceleration (m/s^2).
    delta : float
        Acceleration exponent.
    s0 : float
        Minimum gap (m).
    length : float
        Vehicle length (m).
    """

    v0: float = 30.0
    T: float = 1.0
    a: float = 1.0
    b: float = 1.5
    delta: float = 4.0
    s0: float = 2.0
    length: float = 5.0

    PARAMETERS: ClassVar[tuple[str, ...]] = ("v0", "T", "a", "b", "s0")
    UNITS: ClassVar[dict[str, str]] = {"v0": "m/s", "T": "s", "a": "m/s^2", "b": "m/s^2", "delta": "1",
                                       "s0": "m", "length": "m"}
    KERNEL: ClassVar[int] = 1

    def __post_init__(self) -> None:
        self._check_positive("v0", "T", "a", "b", "delta", "s0")
        if isinstance(self.length, bool) or not (isinstance(self.length, (int, float))
                                                 and math.isfinite(self.length) and self.length >= 0):
            raise InvalidValueError(f"IDM.length must be a finite number >= 0; got {self.length!r}")

    def acceleration(self, s: ArrayLike, v: ArrayLike, v_lead: ArrayLike) -> NDArray[np.float64]:
        """The IDM acceleration (m/s^2); ``-inf`` at a gap of zero or less.

        Parameters
        ----------
        s : array_like
            Spacing, front to front (m).
        v, v_lead : array_like
            Own and leader's velocity (m/s).

        Returns
        -------
        ndarray
        """
        s, v, vl = (np.asarray(x, dtype=float) for x in (s, v, v_lead))
        gap = s - self.length
        desired = self.s0 + np.maximum(0.0, v * self.T + v * (v - vl) / (2 * math.sqrt(self.a * self.b)))
        with np.errstate(divide="ignore", invalid="ignore"):
            acc = self.a * (1 - (v / self.v0) ** self.delta - (desired / gap) ** 2)
        return np.where(gap > 0, acc, -np.inf)

    @property
    def v_max(self) -> float:
        """``v0`` (m/s), approached as the gap grows."""
        return self.v0

    @property
    def spacing_range(self) -> tuple[float, float]:
        """``(length + s0, inf)``: at a gap of ``s0`` the driver stands."""
        return self.length + self.s0, math.inf

    def equilibrium_spacing(self, v: ArrayLike) -> NDArray[np.float64]:
        """``length + (s0 + v T) / sqrt(1 - (v / v0)^delta)`` (infinite at ``v0``).

        Parameters
        ----------
        v : array_like
            Velocity (m/s), in ``[0, v0]``.

        Returns
        -------
        ndarray
        """
        v = np.asarray(v, dtype=float)
        if np.any(~np.isfinite(v)) or np.any(v < 0) or np.any(v > self.v0):
            raise InvalidValueError(f"v must lie in [0, v0={self.v0:g}]; got {v!r}")
        with np.errstate(divide="ignore"):
            return self.length + (self.s0 + v * self.T) / np.sqrt(1 - (v / self.v0) ** self.delta)

    def equilibrium_velocity(self, s: ArrayLike) -> NDArray[np.float64]:
        """The velocity whose equilibrium spacing is `s` (0 at a gap of ``s0`` or less).

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """
        def one(x: float) -> float:
            if not x > self.length + self.s0:
                return 0.0
            if math.isinf(x):
                return self.v0
            # the spacing grows strictly with v on [0, v0): one root
            return float(scipy.optimize.brentq(lambda v: float(self.equilibrium_spacing(v)) - x, 0.0,
                                               self.v0 * (1 - 1e-15), xtol=1e-14, rtol=4 * np.finfo(float).eps))

        s = np.asarray(s, dtype=float)
        return np.vectorize(one, otypes=[float])(s) if s.ndim else np.asarray(one(float(s)))

    def partials(self, s: float) -> tuple[float, float, float]:
        """The partials of the acceleration at the equilibrium of spacing `s` (closed form).

        With ``v = V_e(s)``, ``g = s - length`` and ``s* = s0 + v T``:
        ``f_s = 2 a s*^2 / g^3``,
        ``f_v = -a (delta v^(delta-1) / v0^delta + 2 s* (T + v / (2 sqrt(a b))) / g^2)``,
        ``f_l = a s* v / (g^2 sqrt(a b))``.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        f_s, f_v, f_l : float
        """
        v = float(self.equilibrium_velocity(s))
        g = s - self.length
        desired = self.s0 + v * self.T
        root = math.sqrt(self.a * self.b)
        f_s = 2 * self.a * desired**2 / g**3
        f_v = -self.a * (self.delta * v ** (self.delta - 1) / self.v0**self.delta
                         + 2 * desired * (self.T + v / (2 * root)) / g**2)
        f_l = self.a * desired * v / (g**2 * root)
        return float(f_s), float(f_v), float(f_l)

    def gradient_box(self, s: Box, v: Box, v_lead: Box) -> tuple[Box, Box, Box]:
        """An enclosure of ``(f_s, f_v, f_l)`` over a box of states (every point's, and at the kink of ``max``
        every generalised gradient's).

        Parameters
        ----------
        s, v, v_lead : Box
            Spacing (m), own and leader's velocity (m/s); ``v >= 0`` and a gap ``> 0`` over the box.

        Returns
        -------
        (Box, Box, Box)
        """
        root = 2 * math.sqrt(self.a * self.b)
        gap = s - self.length
        q = v * self.T + v * (v - v_lead) / root
        dq_v, dq_l = self.T + (2.0 * v - v_lead) / root, -v / root
        zero = Box(0.0, 0.0)
        if q.lo > 0:
            dz_v, dz_l = dq_v, dq_l
        elif q.hi < 0:
            dz_v, dz_l = zero, zero
        else:  # the max's kink inside: every slope between its two sides
            dz_v, dz_l = dq_v.hull(zero), dq_l.hull(zero)
        z = q.clip_below(0.0) + self.s0
        f_s = 2 * self.a * z.power(2) / gap.power(3)
        f_v = -self.a * (self.delta * v.power(self.delta - 1) / self.v0**self.delta + 2 * z / gap.power(2) * dz_v)
        f_l = -2 * self.a * z / gap.power(2) * dz_l
        return f_s, f_v, f_l

    @property
    def remainder_scale(self) -> float:
        """1: the IDM's remainder enters its acceleration as it is."""
        return 1.0

    def remainder_bound(self, s: float, radii: tuple[float, float, float]) -> float:
        """``sum_k max |f_k(x) - f_k(x*)| R_k`` over the box: the mean-value bound of the remainder.

        The IDM is nonlinear in all three of its arguments; its gradient is
        enclosed over the box by interval arithmetic (:meth:`gradient_box`), so
        the bound is rigorous (up to rounding, inflated outward) and shrinks
        as ``R^2``.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).
        radii : (float, float, float)
            The largest errors of the spacing (m), the own and the leader's velocity (m/s).

        Returns
        -------
        float
            Infinite where the box reaches a gap of 0 or a negative velocity.
        """
        r_s, r_v, r_l = (float(r) for r in radii)
        v = float(self.equilibrium_velocity(s))
        if s - r_s <= self.length or v - max(r_v, r_l) < 0:
            return math.inf
        boxes = self.gradient_box(Box(s - r_s, s + r_s), Box(v - r_v, v + r_v), Box(v - r_l, v + r_l))
        centre = self.partials(s)
        bound = sum((box - c).magnitude() * r for box, c, r in zip(boxes, centre, (r_s, r_v, r_l)))
        return bound * (1 + 1e-9)
