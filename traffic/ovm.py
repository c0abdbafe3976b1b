"""The Optimal Velocity Model (Bando et al. 1995): pure maths, no simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError

from .car_following import CarFollowingModel

__all__ = ["OVM"]


@dataclass(frozen=True)
class OVM(CarFollowingModel):
    """OVM car following: ``a = alpha (V(s) - v) + beta s'``.

    Defaults are the paper's Table I. ``V(s)`` is 0 below ``s_st``,
    ``v_max`` above ``s_go`` and ``v_max/2 (1 - cos(pi (s - s_st)/(s_go - s_st)))``
    between (Eqs. 4-5). The vehicles are points (``length`` 0): ``s_st`` is
    the spacing at standstill.

    Parameters
    ----------
    alpha : float
        Sensitivity to the optimal velocity (1/s).
    beta : float
        Sensitivity to the velocity difference (1/s).
    s_st, s_go : float
        Spacings (m) below which the driver stops and above which it drives at `v_max`.
    v_max : float
        Largest velocity (m/s).
    """

    alpha: float = 0.6
    beta: float = 0.9
    s_st: float = 5.0
    s_go: float = 35.0
    v_max: float = 30.0

    PARAMETERS: ClassVar[tuple[str, ...]] = ("alpha", "beta", "s_st", "s_go", "v_max")
    UNITS: ClassVar[dict[str, str]] = {"alpha": "1/s", "beta": "1/s", "s_st": "m", "s_go": "m", "v_max": "m/s"}
    KERNEL: ClassVar[int] = 0
    length: ClassVar[float] = 0.0  # type: ignore[misc]  # point vehicles: no field of their own

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "s_st", "s_go", "v_max"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InvalidValueError(f"{name} must be a finite number > 0; got {val!r}")
        if self.s_go <= self.s_st:
            raise InvalidValueError(f"s_go must exceed s_st; got s_st={self.s_st}, s_go={self.s_go}")

    def acceleration(self, s: ArrayLike, v: ArrayLike, v_lead: ArrayLike) -> NDArray[np.float64]:
        """``alpha (V(s) - v) + beta (v_lead - v)`` (m/s^2).

        Parameters
        ----------
        s : array_like
            Spacing (m).
        v, v_lead : array_like
            Own and leader's velocity (m/s).

        Returns
        -------
        ndarray
        """
        v = np.asarray(v, dtype=float)
        return self.alpha * (self.V(s) - v) + self.beta * (np.asarray(v_lead, dtype=float) - v)

    @property
    def spacing_range(self) -> tuple[float, float]:
        """``(s_st, s_go)``: outside it ``V' = 0`` and the linearised driver ignores spacing."""
        return self.s_st, self.s_go

    def check_spacing(self, s: float) -> None:
        """Raise unless ``s_st < s < s_go`` (:meth:`CarFollowingModel.check_spacing`).

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).
        """
        if not self.s_st < s < self.s_go:
            raise InvalidValueError(
                f"equilibrium spacing {s:.6g} m lies outside (s_st, s_go) = ({self.s_st}, {self.s_go}); "
                "there V'(s*) = 0 and the linearised drivers ignore spacing")

    def equilibrium_velocity(self, s: ArrayLike) -> NDArray[np.float64]:
        """The optimal velocity :meth:`V`.

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """
        return self.V(s)

    def equilibrium_spacing(self, v: ArrayLike) -> NDArray[np.float64]:
        """The inverse of :meth:`V` (:meth:`spacing`).

        Parameters
        ----------
        v : array_like
            Velocity (m/s), in ``[0, v_max]``.

        Returns
        -------
        ndarray
        """
        return self.spacing(v)

    def partials(self, s: float) -> tuple[float, float, float]:
        """``(alpha V'(s), -(alpha + beta), beta)``.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        f_s, f_v, f_l : float
        """
        return float(self.alpha * self.dV(s)), -(self.alpha + self.beta), self.beta

    @property
    def relaxation(self) -> float:
        """``alpha`` (1/s)."""
        return self.alpha

    def _phase(self, s):
        return np.pi * (np.asarray(s, dtype=float) - self.s_st) / (self.s_go - self.s_st)

    def V(self, s: ArrayLike) -> NDArray[np.float64]:
        """Optimal velocity, clipped to ``[0, v_max]``.

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """
        s = np.asarray(s, dtype=float)
        mid = self.v_max / 2 * (1 - np.cos(self._phase(s)))
        return np.where(s <= self.s_st, 0.0, np.where(s >= self.s_go, self.v_max, mid))

    def dV(self, s: ArrayLike) -> NDArray[np.float64]:
        """The slope ``V'(s)``: zero outside ``(s_st, s_go)``.

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """
        s = np.asarray(s, dtype=float)
        mid = self.v_max / 2 * np.pi / (self.s_go - self.s_st) * np.sin(self._phase(s))
        return np.where((s <= self.s_st) | (s >= self.s_go), 0.0, mid)

    def curvature(self, lo: float, hi: float) -> float:
        """The largest ``|V''(s)|`` for ``s`` in ``[lo, hi]``.

        ``V'`` is Lipschitz with this constant there (``V`` is once
        continuously differentiable; ``V''`` jumps at ``s_st`` and ``s_go``), so
        ``|V(s* + e) - V(s*) - V'(s*) e| <= curvature e^2 / 2`` on the interval.

        Parameters
        ----------
        lo, hi : float
            Spacings (m), ``lo <= hi``.

        Returns
        -------
        float
        """
        if not lo <= hi:
            raise InvalidValueError(f"lo must be at most hi; got lo={lo!r}, hi={hi!r}")
        a, b = max(lo, self.s_st), min(hi, self.s_go)
        if a > b:
            return 0.0  # V is constant there
        top = 1.0 if a == self.s_st or b == self.s_go else max(abs(math.cos(float(self._phase(x)))) for x in (a, b))
        return self.v_max / 2 * (math.pi / (self.s_go - self.s_st)) ** 2 * top

    def spacing(self, v: ArrayLike) -> NDArray[np.float64]:
        """The spacing whose optimal velocity is `v`: the inverse of :meth:`V` on ``[s_st, s_go]``.

        Parameters
        ----------
        v : array_like
            Velocity (m/s), in ``[0, v_max]``.

        Returns
        -------
        ndarray
            ``s_st + (s_go - s_st) arccos(1 - 2 v / v_max) / pi``.

        Raises
        ------
        InvalidValueError
            For a velocity outside ``[0, v_max]``.
        """
        v = np.asarray(v, dtype=float)
        if np.any(~np.isfinite(v)) or np.any(v < 0) or np.any(v > self.v_max):
            raise InvalidValueError(f"v must lie in [0, v_max={self.v_max:g}]; got {v!r}")
        return self.s_st + (self.s_go - self.s_st) * np.arccos(1 - 2 * v / self.v_max) / np.pi

    def string_stability(self, s: float) -> float:
        """The OVM string-stability criterion (Eq. string_ovm): the general one divided by ``alpha``.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        float
            ``alpha + 2 beta - 2 V'(s)``; >= 0 means string stable.
        """
        return float(self.alpha + 2 * self.beta - 2 * self.dV(s))
