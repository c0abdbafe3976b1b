"""What every car-following model gives the roads: its acceleration, equilibrium and exact linearisation.

A driver follows its leader with an acceleration ``f(s, v, v_lead)`` of its
spacing ``s`` (front to front, so a ring's spacings sum to its circumference;
a model with a vehicle ``length`` sees the gap ``s - length``), its own
velocity and the leader's. At equilibrium every vehicle moves at ``V_e(s)``;
the roads linearise there with the partials of ``f``:

``a~ = f_s s~ + f_v v~ + f_l v~_lead``,  in the blocks' notation
``(a1, a2, a3) = (f_s, -f_v, f_l)`` (:meth:`CarFollowingModel.coefficients`).

A model subclasses :class:`CarFollowingModel` (a frozen dataclass whose
fields are its parameters) and implements the abstract members; the
simulator's compiled kernel knows each model by :attr:`KERNEL` and
:meth:`kernel_parameters`.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import InvalidValueError

__all__ = ["CarFollowingModel"]


class CarFollowingModel(abc.ABC):
    """A car-following model: acceleration ``f(s, v, v_lead)``, its equilibrium and its partials.

    Attributes
    ----------
    PARAMETERS : tuple of str
        The parameters a population of drivers who differ spreads
        (:func:`traffic.drivers.random_drivers`).
    UNITS : dict
        Each parameter's unit, for help texts and tables.
    KERNEL : int
        The simulator kernel's code for the model.
    length : float
        The vehicle's length (m): a spacing below it is a collision.
    """

    PARAMETERS: ClassVar[tuple[str, ...]]
    UNITS: ClassVar[dict[str, str]]
    KERNEL: ClassVar[int]
    length: float

    def _check_positive(self, *names: str) -> None:
        for name in names:
            val = getattr(self, name)
            if isinstance(val, bool) or not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InvalidValueError(f"{type(self).__name__}.{name} must be a finite number > 0; got {val!r}")

    @abc.abstractmethod
    def acceleration(self, s: ArrayLike, v: ArrayLike, v_lead: ArrayLike) -> NDArray[np.float64]:
        """The driver's acceleration (m/s^2).

        Parameters
        ----------
        s : array_like
            Spacing to the leader, front to front (m).
        v, v_lead : array_like
            Own and leader's velocity (m/s).

        Returns
        -------
        ndarray
        """

    @property
    @abc.abstractmethod
    def v_max(self) -> float:
        """The largest equilibrium velocity (m/s), approached or reached as the spacing grows."""

    @property
    @abc.abstractmethod
    def spacing_range(self) -> tuple[float, float]:
        """The open interval of equilibrium spacings (m) where ``V_e`` grows (``V_e' > 0``)."""

    @abc.abstractmethod
    def equilibrium_velocity(self, s: ArrayLike) -> NDArray[np.float64]:
        """``V_e(s)``: the velocity at which ``f(s, v, v) = 0`` (m/s).

        Parameters
        ----------
        s : array_like
            Spacing (m).

        Returns
        -------
        ndarray
        """

    @abc.abstractmethod
    def equilibrium_spacing(self, v: ArrayLike) -> NDArray[np.float64]:
        """The inverse of :meth:`equilibrium_velocity` on :attr:`spacing_range`.

        Parameters
        ----------
        v : array_like
            Velocity (m/s) in ``[0, v_max]`` (at ``v_max`` the spacing may be infinite).

        Returns
        -------
        ndarray
        """

    @abc.abstractmethod
    def partials(self, s: float) -> tuple[float, float, float]:
        """``(f_s, f_v, f_l)``: the partials of the acceleration at the equilibrium of spacing `s`.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        f_s, f_v, f_l : float
            With respect to the spacing (1/s^2), the own and the leader's velocity (1/s).
        """

    @property
    def relaxation(self) -> float | None:
        """The rate (1/s) at which the driver relaxes to a velocity instruction (None: not defined).

        A model with one, ``f = r (V(s) - v) + ...``, can be guided by a
        desired velocity (``guidance="velocity"``: ``V(s)`` replaced by
        ``v* + u``).
        """
        return None

    def curvature(self, lo: float, hi: float) -> float:
        """The largest ``|V''(s)|`` on ``[lo, hi]``, for models of the optimal-velocity form (the OVM, the FVDM).

        Parameters
        ----------
        lo, hi : float
            Spacings (m).

        Returns
        -------
        float
        """
        raise InvalidValueError(f"{type(self).__name__} has no optimal-velocity function whose curvature bounds "
                                "its linearisation's remainder")

    @property
    def remainder_scale(self) -> float:
        """The factor on the linearisation's remainder where it enters the velocity (the relaxation by default).

        Models of the optimal-velocity form ``r (V(s) - v) + g (v_lead - v)``
        are nonlinear in ``V`` alone, so the remainder is ``r`` times ``V``'s.
        """
        if self.relaxation is None:
            raise InvalidValueError(f"{type(self).__name__} has no optimal-velocity form; it bounds its remainder "
                                    "itself")
        return self.relaxation

    def remainder_bound(self, s: float, radii: tuple[float, float, float]) -> float:
        """A bound of ``|f(x* + e) - f(x*) - grad f(x*) e| / remainder_scale`` on a box of errors.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).
        radii : (float, float, float)
            The largest errors of the spacing (m), the own and the leader's velocity (m/s).

        Returns
        -------
        float
            Here ``max |V''| R_s^2 / 2`` (:meth:`curvature`), for models of the optimal-velocity form.
        """
        r = radii[0]
        return self.curvature(s - r, s + r) * r * r / 2

    def check_spacing(self, s: float) -> None:
        """Raise :class:`~sampledata.errors.InvalidValueError` unless `s` is inside :attr:`spacing_range`.

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).
        """
        lo, hi = self.spacing_range
        if not lo < s < hi:
            raise InvalidValueError(
                f"equilibrium spacing {s:.6g} m lies outside {type(self).__name__}'s range ({lo:.6g}, {hi:.6g}) m, "
                "where its equilibrium velocity grows with the spacing")

    def coefficients(self, s: float) -> tuple[float, float, float]:
        """Linearised car-following coefficients ``(a1, a2, a3) = (f_s, -f_v, f_l)`` (the blocks' notation).

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        a1, a2, a3 : float
        """
        f_s, f_v, f_l = self.partials(s)
        return f_s, -f_v, f_l

    def string_stability(self, s: float) -> float:
        """The string-stability criterion of the linearised model.

        A perturbation of the leader's velocity reaches the follower through
        ``(a3 z + a1) / (z^2 + a2 z + a1)``, whose gain is at most 1 at every
        frequency exactly when ``a2^2 - a3^2 - 2 a1 >= 0`` (Wilson and Ward 2011).

        Parameters
        ----------
        s : float
            Equilibrium spacing (m).

        Returns
        -------
        float
            ``a2^2 - a3^2 - 2 a1`` (1/s^2); >= 0 means string stable.
        """
        a1, a2, a3 = self.coefficients(s)
        return float(a2 * a2 - a3 * a3 - 2 * a1)

    def kernel_parameters(self) -> tuple[float, ...]:
        """The parameters in the order the simulator's kernel reads them (the dataclass's fields).

        Returns
        -------
        tuple of float
        """
        return tuple(float(getattr(self, f.name)) for f in dataclasses.fields(self))  # type: ignore[arg-type]
