"""The full velocity difference model (Jiang, Wu and Zhu 2001): pure maths, no simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError

from .car_following import CarFollowingModel

__all__ = ["FVDM"]


@dataclass(frozen=True)
class FVDM(CarFollowingModel):
    """FVDM car following: ``a = kappa (V(s) - v) + lam (v_lead - v)``.

    ``V(s) = V1 + V2 tanh(C1 (s - length) - C2)``, the optimal velocity
    Helbing and Tilch (1998) fitted to Bando's data. The defaults are Jiang,
    Wu and Zhu's (2001, Phys. Rev. E 64, 017101): kappa 0.41 1/s, lambda
    0.5 1/s, V1 6.75 m/s, V2 7.91 m/s, C1 0.13 1/m, C2 1.57, length 5 m.
    Unlike the paper's OVM, ``V`` is smooth and grows at every spacing.

    Parameters
    ----------
    kappa : float
        Sensitivity to the optimal velocity (1/s).
    lam : float
        Sensitivity to the velocity difference (1/s).
    V1, V2 : float
        The optimal velocity's offset and amplitude (m/s), ``V2 > V1``.
    C1 : float
        The optimal velocity's steepness (1/m).
    C2 : float
        Its shift.
    length : float
        Vehicle length (m).
    """

    kappa: float = 0.41
    lam: float = 0.5
    V1: float = 6.75
    V2: float = 7.91
    C1: float = 0.13
    C2: float = 1.57
    length: float = 5.0

    PARAMETERS: ClassVar[tuple[str, ...]] = ("kappa", "lam", "V1", "V2", "C1", "C2")
    UNITS: ClassVar[dict[str, str]] = {"kappa": "1/s", "lam": "1/s", "V1": "m/s", "V2": "m/s", "C1": "1/m",
                                       "C2": "1", "length": "m"}
    KERNEL: ClassVar[int] = 2

    def __post_init__(self) -> None:
        self._check_positive("kappa", "lam", "V1", "V2", "C1", "C2", "length")
        if not self.V2 > self.V1:
            raise InvalidValueError(f"FVDM needs V2 > V1 (a standing equilibrium at some spacing); got V1={self.V1}, "
                                    f"V2={self.V2}")

    def V(self, s: ArrayLike) -> NDArray[np.float64]:
        """The optimal velocity ``V1 + V2 tanh(C1 (s - length) - C2)`` (m/s).

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """
        return self.V1 + self.V2 * np.tanh(self.C1 * (np.asarray(s, dtype=float) - self.length) - self.C2)

    def acceleration(self, s: ArrayLike, v: ArrayLike, v_lead: ArrayLike) -> NDArray[np.float64]:
        """``kappa (V(s) - v) + lam (v_lead - v)`` (m/s^2).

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
        return self.kappa * (self.V(s) - v) + self.lam * (np.asarray(v_lead, dtype=float) - v)

    @property
    def v_max(self) -> float:
        """``V1 + V2`` (m/s), approached as the spacing grows."""
        return self.V1 + self.V2

    @property
    def spacing_range(self) -> tuple[float, float]:
        """From the spacing where ``V = 0`` (below it V is negative) to infinity."""
        return float(self.equilibrium_spacing(0.0)), math.inf

    def equilibrium_velocity(self, s: ArrayLike) -> NDArray[np.float64]:
        """:meth:`V`.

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
        """``length + (atanh((v - V1) / V2) + C2) / C1`` (infinite at ``V1 + V2``).

        Parameters
        ----------
        v : array_like
            Velocity (m/s), in ``[0, V1 + V2]``.

        Returns
        -------
        ndarray
        """
        v = np.asarray(v, dtype=float)
        if np.any(~np.isfinite(v)) or np.any(v < 0) or np.any(v > self.v_max):
            raise InvalidValueError(f"v must lie in [0, V1 + V2 = {self.v_max:g}]; got {v!r}")
        # at V1 + V2 rounding puts the ratio just below 1 (a finite spacing) or past it (atanh's nan): both are inf
        ratio = np.where(v >= self.v_max, 1.0, np.minimum((v - self.V1) / self.V2, 1.0))
        with np.errstate(divide="ignore"):
            return self.length + (np.arctanh(ratio) + self.C2) / self.C1

    def partials(self, s: float) -> tuple[float, float, float]:
        """``(kappa V'(s), -(kappa + lam), lam)`` with ``V' = V2 C1 / cosh^2(C1 (s - length) - C2)``.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        f_s, f_v, f_l : float
        """
        slope = self.V2 * self.C1 / math.cosh(self.C1 * (s - self.length) - self.C2) ** 2
        return float(self.kappa * slope), -(self.kappa + self.lam), self.lam

    def curvature(self, lo: float, hi: float) -> float:
        """The largest ``|V''(s)|`` for ``s`` in ``[lo, hi]`` (as :meth:`traffic.OVM.curvature`).

        ``V'' = -2 V2 C1^2 tanh(x) / cosh^2(x)`` with ``x = C1 (s - length) - C2``,
        whose size peaks where ``tanh^2 x = 1/3``.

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
        xa, xb = (self.C1 * (x - self.length) - self.C2 for x in (lo, hi))
        peak = math.atanh(1 / math.sqrt(3))
        points = [xa, xb] + [x for x in (-peak, peak) if xa < x < xb]
        return 2 * self.V2 * self.C1**2 * max(abs(math.tanh(x)) / math.cosh(x) ** 2 for x in points)

    @property
    def relaxation(self) -> float:
        """``kappa`` (1/s)."""
        return self.kappa
