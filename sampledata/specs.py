"""Timing specifications as values: holds, reaction delays and families of holds, never guessed from a shape.

* :class:`Holds`: ``Holds.periodic(h)``, ``Holds.discrete(values, probabilities)``,
  ``Holds.observed(samples)`` (the empirical law) and ``Holds.random(dist)``
  (a ``scipy.stats`` distribution); :class:`TimingModes` for holds driven by a
  Markov chain.
* :class:`Delay`: ``Delay.constant(r)``, ``Delay.range(lo, hi)`` (the worst case
  over every delay in the range: certificates and counterexamples) and the
  random ones, ``Delay.discrete``, ``Delay.observed`` and ``Delay.random``
  (probabilistic analyses).
* :class:`HoldFamily`: a one-parameter family of hold laws and the meaning of
  its parameter (``HoldFamily.uniform(spread)``: the longest hold;
  ``HoldFamily.exponential()``: the mean; ``HoldFamily.scaled(samples)``: the
  mean; ``HoldFamily.custom(f, parameter=...)``).

Each analysis accepts the kinds that make sense for it and raises a clear
error for the others. A number is unambiguous (a periodic hold, a constant
delay) and so is a ``scipy.stats`` distribution; the older spellings, a pair
``(values, probabilities)`` and a 1-D array of observed holds or delays, warn
(:class:`DeprecationWarning`) and keep their old meaning for one release. A
pair of two numbers and a 2-D array are refused: they have two readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidValueError, warn
from .validation import as_matrix, as_positive, as_real_array
from .laws import Atoms, Law, law_of

__all__ = ["Holds", "Delay", "HoldFamily", "TimingModes"]


def _distribution(x: Any) -> bool:
    return hasattr(x, "cdf") and hasattr(x, "ppf") and hasattr(x, "support")


def _samples(x: ArrayLike, name: str, *, zero: bool) -> NDArray[np.float64]:
    a = as_real_array(x, name)
    if a.ndim > 1:
        raise InvalidValueError(f"{name} must be a 1-D sequence; got shape {a.shape} (for values with "
                                "probabilities pass them as two arguments of .discrete)")
    a = a.ravel()
    if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0) or (not zero and np.any(a == 0)):
        raise InvalidValueError(f"{name} must be a non-empty sequence of finite values "
                                f"{'>= 0' if zero else '> 0'}; got {x!r}")
    return a


def _discrete(values: ArrayLike, probabilities: ArrayLike, name: str, *, zero: bool
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    v = _samples(values, f"{name} values", zero=zero)
    p = as_real_array(probabilities, f"{name} probabilities").ravel()
    if p.shape != v.shape or not np.all(np.isfinite(p)) or np.any(p < 0) or not math.isclose(
            float(p.sum()), 1.0, rel_tol=1e-9):
        raise InvalidValueError(f"{name} probabilities must be {v.size} probabilities >= 0 summing to 1; "
                                f"got {probabilities!r}")
    return v, p


def _law_of(dist: Any, name: str, *, zero: bool) -> Law:
    lo = float(dist.support()[0])
    if math.isnan(lo):
        raise InvalidValueError(f"{name}: {_dist_name(dist)} has parameters scipy.stats rejects (a negative scale, "
                                "say): its support is nan")
    if not (lo >= 0 if zero else lo > 0 or (lo == 0 and hasattr(dist, "pdf"))):
        raise InvalidValueError(f"{name} must be a distribution on {'[0, inf)' if zero else '(0, inf)'}; "
                                f"its support starts at {lo:g}")
    return law_of(dist)


@dataclass(frozen=True, eq=False, repr=False)
class Holds:
    """The holds between updates: one periodic hold, a discrete law, observed holds, or a distribution.

    Build it with :meth:`periodic`, :meth:`discrete`, :meth:`observed` or :meth:`random`.

    Attributes
    ----------
    kind : {"periodic", "discrete", "observed", "random"}
    values, probabilities : ndarray or None
        The atoms of the first three kinds.
    distribution : scipy.stats frozen distribution or None
        The law of a random kind.
    """

    kind: str
    values: NDArray[np.float64] | None = None
    probabilities: NDArray[np.float64] | None = None
    distribution: Any = None

    #: The kinds, and whether each is drawn from a distribution.
    KINDS = {"periodic": False, "discrete": False, "observed": False, "random": True}

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in self.KINDS:
            hint = " (a distribution: Holds.random(distribution))" if _distribution(self.kind) else ""
            got = _dist_name(self.kind) if _distribution(self.kind) else repr(self.kind)
            raise InvalidValueError(f"Holds kind must be one of {sorted(self.KINDS)}; got {got}{hint}; "
                                    "build Holds with Holds.periodic, .discrete, .observed or .random")
        if self.KINDS[self.kind]:
            if not _distribution(self.distribution) or self.values is not None:
                raise InvalidValueError("Holds of kind 'random' need distribution= (a scipy.stats frozen "
                                        "distribution) and no values; use Holds.random(distribution)")
            _law_of(self.distribution, "holds", zero=False)
            return
        if self.values is None or self.probabilities is None or self.distribution is not None:
            raise InvalidValueError(f"Holds of kind {self.kind!r} need values= and probabilities= and no "
                                    f"distribution; use Holds.{self.kind}(...)")
        v, p = _discrete(self.values, self.probabilities, "holds", zero=False)
        if self.kind == "periodic" and v.size != 1:
            raise InvalidValueError(f"periodic Holds have one value; got {v.size}")
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "probabilities", p)

    @classmethod
    def periodic(cls, h: float) -> "Holds":
        """Every hold ``h`` seconds.

        Parameters
        ----------
        h : float
            > 0.

        Returns
        -------
        Holds
        """
        h = as_positive(h, "h")
        return cls("periodic", np.array([h]), np.ones(1))

    @classmethod
    def discrete(cls, values: ArrayLike, probabilities: ArrayLike) -> "Holds":
        """Holds drawn independently from finitely many values.

        Parameters
        ----------
        values : array_like, shape (k,)
            Each > 0.
        probabilities : array_like, shape (k,)
            >= 0, summing to 1.

        Returns
        -------
        Holds
        """
        v, p = _discrete(values, probabilities, "holds", zero=False)
        return cls("discrete", v, p)

    @classmethod
    def observed(cls, samples: ArrayLike) -> "Holds":
        """The empirical law of observed holds (each with the same weight).

        Parameters
        ----------
        samples : array_like, shape (k,)
            Each > 0.

        Returns
        -------
        Holds
        """
        v = _samples(samples, "holds", zero=False)
        return cls("observed", v, np.full(v.size, 1.0 / v.size))

    @classmethod
    def random(cls, distribution: Any) -> "Holds":
        """Holds drawn independently from a ``scipy.stats`` distribution on ``(0, inf)``.

        Parameters
        ----------
        distribution : scipy.stats frozen distribution
            Continuous or discrete.

        Returns
        -------
        Holds
        """
        if not _distribution(distribution):
            raise InvalidValueError(f"Holds.random needs a scipy.stats frozen distribution; got {distribution!r}")
        return cls("random", distribution=distribution)

    def law(self) -> Law:
        """The law of one hold.

        Returns
        -------
        Law
            A :mod:`sampledata.laws` law: atoms, a continuous law or a lattice.
        """
        if self.distribution is not None:
            return _law_of(self.distribution, "holds", zero=False)
        assert self.values is not None and self.probabilities is not None
        return Atoms(self.values, self.probabilities)

    def describe(self) -> str:
        """The holds in a few words.

        Returns
        -------
        str
        """
        if self.kind == "periodic":
            return f"periodic holds of {self.values[0]:g}"  # type: ignore[index]
        if self.kind == "random":
            return f"random holds {_dist_name(self.distribution)}"
        return f"{self.kind} holds ({self.values.size} values)"  # type: ignore[union-attr]

    def __repr__(self) -> str:
        return f"Holds({self.describe()})"


def _dist_name(d: Any) -> str:
    name = getattr(getattr(d, "dist", None), "name", type(d).__name__)
    args = ", ".join([f"{a:g}" if isinstance(a, (int, float)) else repr(a) for a in getattr(d, "args", ())] +
                     [f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v!r}"
                      for k, v in getattr(d, "kwds", {}).items()])
    return f"{name}({args})"


@dataclass(frozen=True, eq=False, repr=False)
class Delay:
    """A reaction delay: a constant, a worst-case range, or a random delay per instruction.

    Build it with :meth:`constant`, :meth:`range`, :meth:`discrete`,
    :meth:`observed` or :meth:`random`.

    Attributes
    ----------
    kind : {"constant", "range", "discrete", "observed", "random"}
    lo, hi : float
        The least and the largest delay (``hi`` may be inf for a random one).
    values, probabilities : ndarray or None
    distribution : scipy.stats frozen distribution or None
    """

    kind: str
    lo: float
    hi: float
    values: NDArray[np.float64] | None = None
    probabilities: NDArray[np.float64] | None = None
    distribution: Any = None

    @classmethod
    def constant(cls, r: float) -> "Delay":
        """Every instruction acts `r` seconds late.

        Parameters
        ----------
        r : float
            >= 0.

        Returns
        -------
        Delay
        """
        r = as_positive(r, "reaction_delay", allow_zero=True)
        return cls("constant", r, r, np.array([r]), np.ones(1))

    @classmethod
    def range(cls, lo: float, hi: float) -> "Delay":
        """Each instruction acts after its own delay in ``[lo, hi]``, whatever the pattern (the worst case).

        Parameters
        ----------
        lo, hi : float
            ``0 <= lo <= hi``.

        Returns
        -------
        Delay
        """
        lo, hi = as_positive(lo, "lo", allow_zero=True), as_positive(hi, "hi", allow_zero=True)
        if lo > hi:
            raise InvalidValueError(f"reaction_delay as a range must be (tau_min, tau_max) with 0 <= tau_min <= "
                                    f"tau_max; got ({lo:g}, {hi:g})")
        return cls("range", lo, hi)

    @classmethod
    def discrete(cls, values: ArrayLike, probabilities: ArrayLike) -> "Delay":
        """Delays drawn independently per instruction from finitely many values.

        Parameters
        ----------
        values : array_like, shape (k,)
            Each >= 0.
        probabilities : array_like, shape (k,)

        Returns
        -------
        Delay
        """
        v, p = _discrete(values, probabilities, "reaction_delay", zero=True)
        return cls("discrete", float(v.min()), float(v.max()), v, p)

    @classmethod
    def observed(cls, samples: ArrayLike) -> "Delay":
        """The empirical law of observed delays.

        Parameters
        ----------
        samples : array_like, shape (k,)

        Returns
        -------
        Delay
        """
        v = _samples(samples, "reaction_delay", zero=True)
        return cls("observed", float(v.min()), float(v.max()), v, np.full(v.size, 1.0 / v.size))

    @classmethod
    def random(cls, distribution: Any) -> "Delay":
        """Delays drawn independently per instruction from a ``scipy.stats`` distribution on ``[0, inf)``.

        Parameters
        ----------
        distribution : scipy.stats frozen distribution

        Returns
        -------
        Delay
        """
        if not _distribution(distribution):
            raise InvalidValueError(f"Delay.random needs a scipy.stats frozen distribution; got {distribution!r}")
        law = _law_of(distribution, "reaction_delay", zero=True)
        return cls("random", law.lo, law.hi, distribution=distribution)

    @property
    def random_kind(self) -> bool:
        """Whether the delay is drawn per instruction (discrete, observed or random)."""
        return self.kind in ("discrete", "observed", "random")

    def law(self) -> Law:
        """The law of one delay (a point mass for a constant).

        Returns
        -------
        Law

        Raises
        ------
        InvalidValueError
            For a range, which has no probabilities.
        """
        if self.kind == "range":
            raise InvalidValueError("a range of delays has no probabilities")
        if self.distribution is not None:
            return _law_of(self.distribution, "reaction_delay", zero=True)
        assert self.values is not None and self.probabilities is not None
        return Atoms(self.values, self.probabilities)

    def describe(self) -> str:
        """The delays in a few words.

        Returns
        -------
        str
        """
        if self.kind == "constant":
            return f"constant delay {self.lo:g}"
        if self.kind == "range":
            return f"every delay in [{self.lo:g}, {self.hi:g}]"
        if self.kind == "random":
            return f"random delays {_dist_name(self.distribution)}"
        return f"{self.kind} delays ({self.values.size} values)"  # type: ignore[union-attr]

    def __repr__(self) -> str:
        return f"Delay({self.describe()})"


@dataclass(frozen=True, eq=False)
class TimingModes:
    """Holds driven by a Markov chain of timing modes (Jitterbug's model).

    In mode ``i`` the next hold is drawn from ``modes[i]``; then the chain moves
    to mode ``j`` with probability ``transition[i, j]``.

    Attributes
    ----------
    modes : tuple of Holds
        One hold law per mode (given as :class:`Holds`, a distribution or a number).
    transition : ndarray, shape (M, M)
        Row-stochastic.
    initial : ndarray, shape (M,)
        Mode probabilities at the first sample (equal by default).
    """

    modes: tuple
    transition: NDArray[np.float64]
    initial: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        M = len(self.modes)
        P = as_matrix(self.transition, "transition", rows=M, cols=M, context="(one row and column per mode)")
        if np.any(P < 0) or not np.allclose(P.sum(axis=1), 1.0, rtol=0, atol=1e-12):
            raise InvalidValueError("transition must have rows of probabilities >= 0 summing to 1")
        pi = np.full(M, 1.0 / M) if self.initial is None else as_real_array(self.initial, "initial").ravel()
        if pi.shape != (M,) or np.any(pi < 0) or not math.isclose(float(pi.sum()), 1.0, rel_tol=1e-12):
            raise InvalidValueError(f"initial must be {M} probabilities >= 0 summing to 1; got {self.initial!r}")
        object.__setattr__(self, "modes", tuple(as_holds(m, f"modes[{i}]", modes=False)
                                                for i, m in enumerate(self.modes)))
        object.__setattr__(self, "transition", P)
        object.__setattr__(self, "initial", pi)

    def describe(self) -> str:
        """The modes in a few words.

        Returns
        -------
        str
        """
        return f"{len(self.modes)} Markov timing modes"


def _deprecated(old: str, new: str) -> None:
    warn(f"{old} is deprecated (it is read as {new}); pass {new} explicitly", DeprecationWarning)


def _pair(x: Any) -> bool:
    return isinstance(x, tuple) and len(x) == 2


def as_holds(x: Any, name: str = "holds", *, modes: bool = True) -> Holds | TimingModes:
    """A :class:`Holds` (or :class:`TimingModes`) from the spellings an analysis accepts.

    Parameters
    ----------
    x
        :class:`Holds`, :class:`TimingModes` (if `modes`), a ``scipy.stats``
        distribution, a number (a periodic hold), or the deprecated pair
        ``(values, probabilities)`` and 1-D array of observed holds.
    name : str
        The argument's name, for the messages.
    modes : bool
        Whether :class:`TimingModes` is accepted.

    Returns
    -------
    Holds or TimingModes
    """
    if isinstance(x, Holds):
        return x
    if isinstance(x, TimingModes):
        if not modes:
            raise InvalidValueError(f"{name} may not be TimingModes here")
        return x
    if isinstance(x, Delay):
        raise InvalidValueError(f"{name} must be holds (sd.Holds...); got a reaction delay {x!r}")
    if _distribution(x):
        return Holds.random(x)
    if isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool):
        return Holds.periodic(float(x))
    if _pair(x):
        if all(np.ndim(v) == 0 for v in x):
            raise InvalidValueError(f"{name}={x!r} is ambiguous (one hold {x[0]!r} with probability {x[1]!r}, "
                                    f"or two observed holds): pass sd.Holds.discrete(values, probabilities) or "
                                    f"sd.Holds.observed(samples)")
        _deprecated(f"{name}=(values, probabilities)", "sd.Holds.discrete(values, probabilities)")
        return Holds.discrete(*x)
    if isinstance(x, (list, tuple, np.ndarray)):
        if np.ndim(x) != 1:
            raise InvalidValueError(f"{name} has shape {np.shape(x)}; observed holds are 1-D (pass "
                                    f"sd.Holds.observed(samples) or sd.Holds.discrete(values, probabilities))")
        _deprecated(f"{name} as an array of observed holds", "sd.Holds.observed(samples)")
        return Holds.observed(x)
    raise InvalidValueError(f"{name} must be sd.Holds, sd.TimingModes or a scipy.stats distribution; got {x!r}")


def as_delay(x: Any, name: str = "reaction_delay", *, kinds: tuple[str, ...], purpose: str) -> Delay:
    """A :class:`Delay` from the spellings an analysis accepts, refused where its kind does not apply.

    Parameters
    ----------
    x
        :class:`Delay`, a number (a constant), a ``scipy.stats`` distribution
        (random), or a deprecated pair or array (read as the analysis did).
    name : str
    kinds : tuple of str
        The kinds accepted: some of "constant", "range", "random" (the random ones).
    purpose : str
        The analysis, for the messages.

    Returns
    -------
    Delay
    """
    if isinstance(x, Delay):
        d = x
    elif _distribution(x):
        d = Delay.random(x)
    elif np.ndim(x) == 0 and not _pair(x):
        d = Delay.constant(float(x))
    elif _pair(x) and "range" in kinds:
        _deprecated(f"{name}=(lo, hi)", "sd.Delay.range(lo, hi)")
        d = Delay.range(*x)
    elif _pair(x) and "random" in kinds:
        if all(np.ndim(v) == 0 for v in x):
            raise InvalidValueError(f"{name}={x!r} is ambiguous (the range [{x[0]}, {x[1]}], or a delay {x[0]} "
                                    f"with probability {x[1]}): pass sd.Delay.discrete(values, probabilities); "
                                    f"{purpose} does not take a range (it has no probabilities)")
        _deprecated(f"{name}=(values, probabilities)", "sd.Delay.discrete(values, probabilities)")
        d = Delay.discrete(*x)
    elif "random" in kinds and np.ndim(x) == 1:
        _deprecated(f"{name} as an array of observed delays", "sd.Delay.observed(samples)")
        d = Delay.observed(x)
    else:
        raise InvalidValueError(f"{name} must be a number >= 0 or an sd.Delay for {purpose}; got {x!r}")
    kind = "random" if d.random_kind else d.kind
    if kind not in kinds:
        allowed = {"constant": "Delay.constant", "range": "Delay.range", "random": "a random Delay"}
        raise InvalidValueError(f"{purpose} takes {' or '.join(allowed[k] for k in kinds)} as {name}; "
                                f"got {d!r}")
    return d


@dataclass(frozen=True, eq=False, repr=False)
class HoldFamily:
    """A one-parameter family of hold laws ``a -> Holds``, and what its parameter ``a`` is.

    Build it with :meth:`uniform`, :meth:`exponential`, :meth:`scaled` or :meth:`custom`.

    Attributes
    ----------
    name : str
    parameter : str
        What ``a`` is: "longest hold", "mean hold" or a caller's word.
    at : callable
        ``a -> Holds``.
    mean : callable
        ``a -> the mean hold``.
    """

    name: str
    parameter: str
    at: Callable[[float], Holds] = field(repr=False)
    mean: Callable[[float], float] = field(repr=False)

    @classmethod
    def uniform(cls, spread: float = 1.0) -> "HoldFamily":
        """Holds uniform on ``[(1 - spread) a, a]``; ``a`` is the longest hold.

        Parameters
        ----------
        spread : float, optional
            In ``(0, 1]``.

        Returns
        -------
        HoldFamily
        """
        import scipy.stats

        spread = as_positive(spread, "spread")
        if spread > 1:
            raise InvalidValueError(f"spread must be in (0, 1]; got {spread}")
        return cls(f"uniform (spread {spread:g})", "longest hold",
                   lambda a: Holds.random(scipy.stats.uniform((1 - spread) * a, spread * a)),
                   lambda a: a * (1 - spread / 2))

    @classmethod
    def exponential(cls) -> "HoldFamily":
        """Exponential holds of mean ``a`` (updates at the events of a Poisson process).

        Returns
        -------
        HoldFamily
        """
        import scipy.stats

        return cls("exponential", "mean hold", lambda a: Holds.random(scipy.stats.expon(scale=a)), lambda a: a)

    @classmethod
    def scaled(cls, samples: ArrayLike) -> "HoldFamily":
        """Observed holds scaled so that their mean is ``a`` (their empirical law).

        Parameters
        ----------
        samples : array_like, shape (k,)

        Returns
        -------
        HoldFamily
        """
        s = _samples(samples, "samples", zero=False)
        return cls(f"observed holds ({s.size})", "mean hold", lambda a: Holds.observed(s * (a / float(s.mean()))),
                   lambda a: a)

    @classmethod
    def custom(cls, f: Callable[[float], Any], parameter: str = "parameter", name: str = "custom") -> "HoldFamily":
        """Any ``a -> holds`` (as an analysis accepts them).

        Parameters
        ----------
        f : callable
        parameter : str, optional
            What ``a`` is, for the results.
        name : str, optional

        Returns
        -------
        HoldFamily
        """
        def at(a: float) -> Holds:
            h = as_holds(f(a), "family(a)", modes=False)
            assert isinstance(h, Holds)
            return h

        return cls(name, parameter, at, lambda a: at(a).law().mean())

    def __repr__(self) -> str:
        return f"HoldFamily({self.name}, a = {self.parameter})"


def as_family(x: Any, spread: float = 1.0) -> HoldFamily:
    """A :class:`HoldFamily` from a family, ``"uniform"``, ``"exponential"``, a callable, or (deprecated) samples."""
    if isinstance(x, HoldFamily):
        return x
    if isinstance(x, str):
        if x == "uniform":
            return HoldFamily.uniform(spread)
        if x == "exponential":
            return HoldFamily.exponential()
        raise InvalidValueError(f"family must be 'uniform', 'exponential' or an sd.HoldFamily; got {x!r}")
    if callable(x):
        return HoldFamily.custom(x)
    if isinstance(x, (list, tuple, np.ndarray)):
        try:
            s = _samples(x, "family", zero=False)
        except InvalidValueError:
            raise InvalidValueError("family as observed holds must be a non-empty array of finite holds > 0"
                                    ) from None
        _deprecated("family as an array of observed holds", "sd.HoldFamily.scaled(samples)")
        return HoldFamily.scaled(s)
    raise InvalidValueError(f"family must be an sd.HoldFamily, 'uniform', 'exponential' or a callable; got {x!r}")
