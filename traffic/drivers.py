"""Drivers who differ: one OVM per vehicle, random populations, and their common equilibrium.

A road's `ovm` is one :class:`~traffic.OVM` (every driver alike) or a
sequence of ``n`` of them. At equilibrium every vehicle moves at one velocity
``v*`` and vehicle ``i`` keeps the spacing ``s_i(v*)`` at which its own
optimal velocity is ``v*`` (:meth:`OVM.spacing`); on a ring the spacings sum
to the circumference, on an open road to ``n`` times the mean spacing. The
sum grows strictly with ``v*``, so the equilibrium is found by bisection when
it exists, and every spacing must lie strictly inside its driver's
``(s_st, s_go)`` (elsewhere ``V' = 0`` and the linearised driver ignores
spacing).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import DimensionError, InvalidValueError

from .ovm import OVM

__all__ = ["drivers", "random_drivers", "common_equilibrium", "NoEquilibriumError"]

PARAMETERS = ("alpha", "beta", "s_st", "s_go", "v_max")


class NoEquilibriumError(InvalidValueError):
    """No common velocity puts every driver's spacing inside its ``(s_st, s_go)``."""


def drivers(n: int, ovm: OVM = OVM(), **params: ArrayLike) -> tuple[OVM, ...]:
    """One OVM per vehicle: `ovm` with some parameters given per vehicle.

    Parameters
    ----------
    n : int
        Vehicles, >= 1.
    ovm : OVM, optional
        The parameters not given.
    **params : float or array_like, shape (n,)
        Any of ``alpha, beta, s_st, s_go, v_max``, each a number (every
        driver) or one value per vehicle.

    Returns
    -------
    tuple of OVM, length n

    Examples
    --------
    >>> d = drivers(3, beta=[0.8, 0.9, 1.0])
    >>> [x.beta for x in d]
    [0.8, 0.9, 1.0]
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InvalidValueError(f"n must be an integer >= 1; got {n!r}")
    unknown = sorted(set(params) - set(PARAMETERS))
    if unknown:
        raise InvalidValueError(f"unknown OVM parameters {unknown}; the parameters are {PARAMETERS}")
    columns = {}
    for name, value in params.items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise DimensionError(f"{name} has shape {arr.shape}; expected a number or shape ({n},), one per vehicle")
        columns[name] = arr
    return tuple(dataclasses.replace(ovm, **{k: float(v[i]) for k, v in columns.items()}) for i in range(n))


def random_drivers(n: int, spread: float = 0.0, *, seed: Any = None, ovm: OVM = OVM(),
                   ranges: Mapping[str, tuple[float, float]] | None = None) -> tuple[OVM, ...]:
    """A random population: each parameter of each driver uniform in ``ovm``'s value times ``[1 - spread, 1 + spread]``.

    Parameters
    ----------
    n : int
        Vehicles.
    spread : float, optional
        Relative half-width, in ``[0, 1)``; 0 gives ``n`` copies of `ovm`.
    seed : int or numpy.random.Generator, optional
        The same seed gives the same population.
    ovm : OVM, optional
        The nominal driver.
    ranges : mapping of str to (float, float), optional
        Parameters drawn uniformly from a range of their own instead, e.g.
        ``{"beta": (0.8, 1.0)}``.

    Returns
    -------
    tuple of OVM, length n
    """
    if not (isinstance(spread, (int, float, np.floating)) and 0 <= spread < 1):
        raise InvalidValueError(f"spread must be a number in [0, 1); got {spread!r}")
    ranges = dict(ranges or {})
    unknown = sorted(set(ranges) - set(PARAMETERS))
    if unknown:
        raise InvalidValueError(f"ranges names unknown OVM parameters {unknown}; the parameters are {PARAMETERS}")
    for name, pair in ranges.items():
        if np.shape(pair) != (2,) or not 0 < pair[0] <= pair[1] < np.inf:
            raise InvalidValueError(f"ranges[{name!r}] must be (low, high) with 0 < low <= high; got {pair!r}")
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1 - spread, 1 + spread, size=(n, len(PARAMETERS)))
    values = {name: factors[:, j] * getattr(ovm, name) for j, name in enumerate(PARAMETERS)}
    for name, (low, high) in ranges.items():
        values[name] = rng.uniform(low, high, size=n)
    bad = values["s_go"] <= values["s_st"]
    if np.any(bad):
        raise InvalidValueError(f"spread={spread:g} draws s_go <= s_st for {int(bad.sum())} drivers; use a smaller "
                                "spread")
    return drivers(n, ovm, **values)


def as_drivers(ovm: OVM | Sequence[OVM], n: int) -> tuple[OVM, ...]:
    """A road's `ovm` argument as one OVM per vehicle."""
    if isinstance(ovm, OVM):
        return (ovm,) * n
    if isinstance(ovm, (str, bytes)) or not isinstance(ovm, Sequence):
        raise InvalidValueError(f"ovm must be a traffic.OVM or a sequence of n={n} of them; got {type(ovm).__name__}")
    if len(ovm) != n:
        raise DimensionError(f"ovm has {len(ovm)} drivers; expected one per vehicle, n={n}")
    for i, d in enumerate(ovm):
        if not isinstance(d, OVM):
            raise InvalidValueError(f"ovm[{i}] must be a traffic.OVM; got {type(d).__name__}")
    return tuple(ovm)


def common_equilibrium(population: Sequence[OVM], total: float) -> tuple[NDArray[np.float64], float]:
    """The spacings and common velocity at which every driver is at rest relative to its leader.

    Parameters
    ----------
    population : sequence of OVM
    total : float
        The spacings' sum (m): a ring's circumference, or ``n`` times an open
        road's mean spacing.

    Returns
    -------
    spacings : ndarray, shape (n,)
        ``s_i(v*)``, each strictly inside its driver's ``(s_st, s_go)``.
    v_star : float

    Raises
    ------
    NoEquilibriumError
        When `total` is at most the sum of the ``s_st`` (every driver stopped)
        or at least the spacings' sum at the slowest driver's ``v_max``.
    """
    top = min(d.v_max for d in population)

    def excess(v: float) -> float:
        return float(sum(float(d.spacing(v)) for d in population)) - total

    low, high = excess(0.0), excess(top)
    if not low < 0 < high:
        raise NoEquilibriumError(
            f"no equilibrium: the spacings must sum to {total:g} m, but with every driver inside (s_st, s_go) they "
            f"sum to between {low + total:g} m (all stopped) and {high + total:g} m (at the slowest driver's "
            f"v_max = {top:g} m/s)")
    v = float(scipy.optimize.brentq(excess, 0.0, top, xtol=1e-13, rtol=4 * np.finfo(float).eps))
    spacings = np.array([float(d.spacing(v)) for d in population])
    inside = np.array([d.s_st < s < d.s_go for d, s in zip(population, spacings)])
    if not np.all(inside):
        raise NoEquilibriumError(f"no equilibrium inside every driver's (s_st, s_go): vehicles "
                                 f"{list(np.flatnonzero(~inside) + 1)} sit at an end at v* = {v:g} m/s")
    return spacings, v
