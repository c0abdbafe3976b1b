"""Counterexamples: the most destabilising repeated pattern of holds (and delays) in a box.

A certificate claims every pattern of holds in its box; :func:`destabilising_pattern`
searches the box for a repeated pattern whose growth per sample is at least 1,
which disproves any such claim.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidValueError, warn
from ..lmi.jitter import JitterFamily
from ..loop import HeldLoop
from ..results import AnswerKind, Result
from ..specs import as_delay
from ..validation import as_count, as_positive
from .._blas import one_blas_thread

__all__ = ["HoldPattern", "destabilising_pattern"]


@dataclass(frozen=True, repr=False)
class HoldPattern(Result):
    """The most destabilising repeated pattern of holds (and delays) a search found (:func:`destabilising_pattern`).

    Attributes
    ----------
    holds : tuple of float
        One repetition of the pattern.
    radius : float
        Spectral radius of the lifted maps' product over one repetition.
    growth : float
        ``radius ** (1 / len(holds))``: the growth per sample when the pattern
        repeats; at least 1 means the repeated pattern is unstable.
    reaction_delay : float
        The constant delay of every instruction, or the shortest of a range.
    shortest, delta : float
        The holds searched, ``[shortest, delta]``.
    searched : int
        Products evaluated.
    delays : tuple of float
        Each instruction's delay in the pattern, when a range was searched (empty otherwise).
    longest_delay : float
        The longest delay of the range searched (``reaction_delay`` for a constant delay).
    """

    holds: tuple[float, ...]
    radius: float
    growth: float
    reaction_delay: float
    shortest: float
    delta: float
    searched: int
    delays: tuple[float, ...] = ()
    longest_delay: float = 0.0

    @property
    def destabilising(self) -> bool:
        """True when repeating the pattern makes the loop unstable (``growth >= 1``)."""
        return self.growth >= 1.0

    @property
    def kind(self) -> AnswerKind:
        """``EXACT`` for a destabilising pattern (its product's spectral radius), ``ESTIMATED`` otherwise (a search)."""
        return AnswerKind.EXACT if self.destabilising else AnswerKind.ESTIMATED

    def summary(self) -> str:
        """The pattern, its growth per sample and the box searched.

        Returns
        -------
        str
        """
        verdict = "destabilising" if self.destabilising else "no destabilising pattern found"
        pattern = ", ".join(f"{h:.4g}" for h in self.holds)
        if self.delays:
            delay = f", delays in [{self.reaction_delay:g}, {self.longest_delay:g}]"
            pattern += "; delays " + ", ".join(f"{t:.4g}" for t in self.delays)
        else:
            delay = f", reaction delay {self.reaction_delay:g}" if self.reaction_delay else ""
        return (f"HoldPattern in [{self.shortest:g}, {self.delta:g}]{delay}: {verdict}\n"
                f"  repeated holds ({pattern}): growth {self.growth:.6g} per sample "
                f"(radius {self.radius:.6g} per repetition); {self.searched} products searched")


@one_blas_thread
def destabilising_pattern(loop: HeldLoop, delta: float, *, shortest: float | None = None,
                          reaction_delay: Any = 0.0, length: int = 4, grid_size: int = 16,
                          delay_grid: int = 4, max_products: int = 100_000, refine: int = 3,
                          grid: int | None = None) -> HoldPattern:
    """Search for a repeated pattern of holds in ``[shortest, delta]`` (and delays) that makes the loop unstable.

    Every pattern of up to `length` holds from an equally spaced grid of the
    box is tried (one of each cyclic rotation), the one whose repetition grows
    fastest is refined by golden-section search on each hold (and delay) in
    turn, and it is returned with its growth per sample. A growth of 1 or
    more is a counterexample to any claim of stability for every pattern in
    the box: the periodic repetition of those holds is unstable. Below 1 it
    is only what the search found, not a proof.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
    delta : float
        The longest hold, > 0.
    shortest : float, optional
        The shortest hold: the loop's own (a digital loop's period), the
        (longest) reaction delay, or ``delta / grid_size`` by default.
    reaction_delay : float or Delay, optional
        A constant delay of every instruction (a number or ``Delay.constant``),
        or ``Delay.range(tau_min, tau_max)``, in which each instruction's delay
        varies (static gain); the holds must then be at least the longest
        delay (one pending instruction, as the lifted certificates). The pair
        ``(tau_min, tau_max)`` is the deprecated spelling of the range.
    length : int, optional
        Longest pattern tried on the grid.
    grid_size : int, optional
        Grid holds in the box.
    delay_grid : int, optional
        Grid delays in a range of delays.
    max_products : int, optional
        Products of maps evaluated at most (the search's budget).
    refine : int, optional
        Sweeps of the golden-section refinement.
    grid : int, optional
        Deprecated spelling of `grid_size`; warns.

    Returns
    -------
    HoldPattern
    """
    delta = as_positive(delta, "delta")
    spec = as_delay(reaction_delay, kinds=("constant", "range"), purpose="destabilising_pattern")
    ranged = spec.kind == "range" and spec.hi > spec.lo
    lo, hi = spec.lo, spec.hi
    size_name = "grid_size"
    if grid is not None:
        warn("destabilising_pattern(..., grid=) is deprecated: the count is grid_size, as everywhere",
             DeprecationWarning)
        grid_size, size_name = grid, "grid"
    for name, value, least in (("length", length, 1), (size_name, grid_size, 1), ("max_products", max_products, 1),
                               ("refine", refine, 0), ("delay_grid", delay_grid, 1)):
        as_count(value, name, least)
    if shortest is None:
        own = loop.shortest_hold()
        shortest = max(hi, own if own is not None else delta / grid_size)
    shortest = as_positive(shortest, "shortest")
    if shortest > delta or shortest < hi:
        raise InvalidValueError(f"shortest must be in [reaction_delay, delta] = [{hi:g}, {delta:g}]; "
                                f"got {shortest:g}")

    # with a delay, the maps of (x_k, u_{k-1}) for holds >= every delay, as the lifted delayed certificates'
    jitter = JitterFamily(loop) if hi > 0 else None  # type: ignore[arg-type]

    def phi(h: float, tau: float) -> NDArray[np.float64]:
        return jitter.maps(h, tau)[0] if jitter is not None else loop.lifted_matrix(h)

    taus = np.linspace(lo, hi, delay_grid) if ranged else np.array([lo])
    symbols = [(float(h), float(t)) for h in np.linspace(shortest, delta, grid_size) for t in taus]
    maps = [phi(*p) for p in symbols]

    def growth(pattern: list[tuple[float, float]]) -> float:
        product = np.eye(maps[0].shape[0])
        for p in pattern:
            product = phi(*p) @ product
        return float(np.max(np.abs(np.linalg.eigvals(product)))) ** (1.0 / len(pattern))

    best = [symbols[-1]]
    best_growth, searched = -1.0, 0
    for L in range(1, length + 1):
        for word in itertools.product(range(len(symbols)), repeat=L):
            if searched >= max_products:
                break
            if any(word[i:] + word[:i] < word for i in range(1, L)) or any(
                    L % p == 0 and word == word[:p] * (L // p) for p in range(1, L)):
                continue  # a rotation, or a repetition, of a pattern already tried
            product = maps[word[0]]
            for i in word[1:]:
                product = maps[i] @ product
            searched += 1
            g = float(np.max(np.abs(np.linalg.eigvals(product)))) ** (1.0 / L)
            if g > best_growth:
                best, best_growth = [symbols[i] for i in word], g
    pattern = list(best)
    steps: tuple[tuple[int, float, float, float], ...] = ((0, shortest, delta, (delta - shortest) / grid_size),
                                                          (1, lo, hi, (hi - lo) / delay_grid))
    for _ in range(refine):  # golden-section ascent on each hold (and delay) in turn
        for i in range(len(pattern)):
            for j, bottom, top, step in steps[:2 if ranged else 1]:
                def at(x: float, i: int = i, j: int = j) -> float:
                    p = list(pattern[i])
                    p[j] = x
                    return growth(pattern[:i] + [(p[0], p[1])] + pattern[i + 1:])
                x = _golden_max(at, max(bottom, pattern[i][j] - step), min(top, pattern[i][j] + step), pattern[i][j])
                pattern[i] = (x, pattern[i][1]) if j == 0 else (pattern[i][0], x)
                searched += 1
    g = growth(pattern)
    if g < best_growth:  # the refinement never loses what the grid found
        pattern, g = best, best_growth
    delays = tuple(p[1] for p in pattern) if ranged else ()
    return HoldPattern(tuple(p[0] for p in pattern), g ** len(pattern), g, lo, shortest, delta, searched, delays, hi)


def _golden_max(f: Callable[[float], float], lo: float, hi: float, start: float, iterations: int = 30) -> float:
    """A maximiser of `f` on ``[lo, hi]`` by golden-section search, never worse than `start`."""
    r = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
    x = c if fc >= fd else d
    return x if f(x) >= f(start) else start
