"""Drivers who differ: one model per vehicle, random populations, and their common equilibrium.

A road's `model` is one car-following model (:class:`~traffic.OVM`,
:class:`~traffic.IDM`, :class:`~traffic.FVDM`: every driver alike) or a
sequence of ``n`` of them, of one kind or of several. At equilibrium every
vehicle moves at one velocity ``v*`` and vehicle ``i`` keeps the spacing
``s_i(v*)`` at which its own equilibrium velocity is ``v*``
(:meth:`~traffic.car_following.CarFollowingModel.equilibrium_spacing`); on a
ring the spacings sum to the circumference, on an open road to ``n`` times
the mean spacing. The sum grows strictly with ``v*``, so the equilibrium is
found by bisection when it exists, and every spacing must lie strictly inside
its driver's :attr:`~traffic.car_following.CarFollowingModel.spacing_range`
(the OVM's ``(s_st, s_go)``: elsewhere ``V' = 0`` and the linearised driver
ignores spacing).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from sampledata.errors import DimensionError, InvalidValueError

from .car_following import CarFollowingModel
from .ovm import OVM

__all__ = ["drivers", "random_drivers", "common_equilibrium", "NoEquilibriumError"]


class NoEquilibriumError(InvalidValueError):
    """No common velocity puts every driver's spacing inside its model's spacing range."""


def _fields(model: CarFollowingModel) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(model))  # type: ignore[arg-type]


def drivers(n: int, model: CarFollowingModel = OVM(), **params: ArrayLike) -> tuple[CarFollowingModel, ...]:
    """One driver per vehicle: `model` with some parameters given per vehicle.

    Parameters
    ----------
    n : int
        Vehicles, >= 1.
    model : car-following model, optional
        The kind of driver and the parameters not given (:class:`~traffic.OVM` by default).
    **params : float or array_like, shape (n,)
        Any of the model's parameters (the OVM's ``alpha, beta, s_st, s_go,
        v_max``), each a number (every driver) or one value per vehicle.

    Returns
    -------
    tuple of the model's class, length n

    Examples
    --------
    >>> d = drivers(3, beta=[0.8, 0.9, 1.0])
    >>> [x.beta for x in d]
    [0.8, 0.9, 1.0]
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InvalidValueError(f"n must be an integer >= 1; got {n!r}")
    names = _fields(_model(model))
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise InvalidValueError(f"unknown {type(model).__name__} parameters {unknown}; the parameters are {names}")
    columns = {}
    for name, value in params.items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise DimensionError(f"{name} has shape {arr.shape}; expected a number or shape ({n},), one per vehicle")
        columns[name] = arr
    return tuple(dataclasses.replace(model, **{k: float(v[i]) for k, v in columns.items()})  # type: ignore
                 for i in range(n))


def _model(model: Any) -> CarFollowingModel:
    if not isinstance(model, CarFollowingModel):
        raise InvalidValueError(f"model must be a car-following model (traffic.OVM, traffic.IDM, traffic.FVDM); "
                                f"got {type(model).__name__}")
    return model


def random_drivers(n: int, spread: float = 0.0, *, seed: Any = None, model: CarFollowingModel | None = None,
                   ranges: Mapping[str, tuple[float, float]] | None = None,
                   ovm: CarFollowingModel | None = None) -> tuple[CarFollowingModel, ...]:
    """A random population: each parameter of each driver uniform in the model's value times ``1 +- spread``.

    The parameters drawn are the model's ``PARAMETERS`` (the OVM's five; the
    IDM's ``v0, T, a, b, s0``, its exponent and length kept).

    Parameters
    ----------
    n : int
        Vehicles.
    spread : float, optional
        Relative half-width, in ``[0, 1)``; 0 gives ``n`` copies of `model`.
    seed : int or numpy.random.Generator, optional
        The same seed gives the same population.
    model : car-following model, optional
        The nominal driver (the paper's :class:`~traffic.OVM` by default).
    ranges : mapping of str to (float, float), optional
        Parameters drawn uniformly from a range of their own instead, e.g.
        ``{"beta": (0.8, 1.0)}``.
    ovm : car-following model, optional
        The old name of `model`.

    Returns
    -------
    tuple of the model's class, length n
    """
    model = _model(renamed_model(model, ovm))
    parameters = type(model).PARAMETERS
    if not (isinstance(spread, (int, float, np.floating)) and 0 <= spread < 1):
        raise InvalidValueError(f"spread must be a number in [0, 1); got {spread!r}")
    ranges = dict(ranges or {})
    unknown = sorted(set(ranges) - set(parameters))
    if unknown:
        raise InvalidValueError(f"ranges names unknown {type(model).__name__} parameters {unknown}; the parameters "
                                f"drawn are {parameters}")
    for name, pair in ranges.items():
        if np.shape(pair) != (2,) or not 0 < pair[0] <= pair[1] < np.inf:
            raise InvalidValueError(f"ranges[{name!r}] must be (low, high) with 0 < low <= high; got {pair!r}")
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1 - spread, 1 + spread, size=(n, len(parameters)))
    values = {name: factors[:, j] * getattr(model, name) for j, name in enumerate(parameters)}
    for name, (low, high) in ranges.items():
        values[name] = rng.uniform(low, high, size=n)
    try:
        return drivers(n, model, **values)
    except InvalidValueError as exc:  # e.g. an OVM's s_go drawn below its s_st
        raise InvalidValueError(f"spread={spread:g} draws a driver {type(model).__name__} does not allow ({exc}); "
                                "use a smaller spread") from None


def renamed_model(model: Any, ovm: Any, default: Any = None) -> Any:
    """`model`, or its old name `ovm` where only that was given; neither: `default` (the paper's OVM when None)."""
    if ovm is None:
        return (OVM() if default is None else default) if model is None else model
    if model is not None:
        raise InvalidValueError("give model= (ovm= is its old name), not both")
    return ovm


def as_drivers(model: CarFollowingModel | Sequence[CarFollowingModel], n: int) -> tuple[CarFollowingModel, ...]:
    """A road's `model` argument as one driver per vehicle."""
    if isinstance(model, CarFollowingModel):
        return (model,) * n
    if isinstance(model, (str, bytes)) or not isinstance(model, Sequence):
        raise InvalidValueError(f"model must be a car-following model (traffic.OVM, traffic.IDM, traffic.FVDM) or a "
                                f"sequence of n={n} of them; got {type(model).__name__}")
    if len(model) != n:
        raise DimensionError(f"model has {len(model)} drivers; expected one per vehicle, n={n}")
    for i, d in enumerate(model):
        if not isinstance(d, CarFollowingModel):
            raise InvalidValueError(f"model[{i}] must be a car-following model; got {type(d).__name__}")
    return tuple(model)


def common_equilibrium(population: Sequence[CarFollowingModel], total: float) -> tuple[NDArray[np.float64], float]:
    """The spacings and common velocity at which every driver is at rest relative to its leader.

    Parameters
    ----------
    population : sequence of car-following models
    total : float
        The spacings' sum (m): a ring's circumference, or ``n`` times an open
        road's mean spacing.

    Returns
    -------
    spacings : ndarray, shape (n,)
        ``s_i(v*)``, each strictly inside its driver's spacing range.
    v_star : float

    Raises
    ------
    NoEquilibriumError
        When `total` is at most the spacings' sum with every driver stopped,
        or at least their sum at the slowest driver's ``v_max``.
    """
    top = min(d.v_max for d in population)

    def excess(v: float) -> float:
        return float(sum(float(d.equilibrium_spacing(v)) for d in population)) - total

    low, high = excess(0.0), excess(top)
    if math.isinf(high):  # a model that reaches v_max only at an infinite spacing (the IDM, the FVDM)
        top = top * (1 - 1e-12)
        high = excess(top)
    if not low < 0 < high:
        raise NoEquilibriumError(
            f"no equilibrium: the spacings must sum to {total:g} m, but with every driver inside its range they "
            f"sum to between {low + total:g} m (all stopped) and {high + total:g} m (at the slowest driver's "
            f"v_max = {top:g} m/s)")
    v = float(scipy.optimize.brentq(excess, 0.0, top, xtol=1e-13, rtol=4 * np.finfo(float).eps))
    spacings = np.array([float(d.equilibrium_spacing(v)) for d in population])
    inside = np.array([d.spacing_range[0] < s < d.spacing_range[1] for d, s in zip(population, spacings)])
    if not np.all(inside):
        raise NoEquilibriumError(f"no equilibrium inside every driver's spacing range: vehicles "
                                 f"{list(np.flatnonzero(~inside) + 1)} sit at an end at v* = {v:g} m/s")
    return spacings, v
