"""Interval enclosures of the few expressions a remainder bound needs (rounding inflated outward)."""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Outward inflation of every result: floating-point rounding stays inside the enclosure.
SLACK = 1e-12


@dataclass(frozen=True)
class Box:
    """The closed interval ``[lo, hi]``."""

    lo: float
    hi: float

    def _out(self) -> "Box":
        pad = SLACK * max(abs(self.lo), abs(self.hi)) + 1e-300
        return Box(self.lo - pad, self.hi + pad)

    def __add__(self, other: "Box | float") -> "Box":
        o = _box(other)
        return Box(self.lo + o.lo, self.hi + o.hi)._out()

    __radd__ = __add__

    def __neg__(self) -> "Box":
        return Box(-self.hi, -self.lo)

    def __sub__(self, other: "Box | float") -> "Box":
        return self + (-_box(other))

    def __rsub__(self, other: float) -> "Box":
        return _box(other) - self

    def __mul__(self, other: "Box | float") -> "Box":
        o = _box(other)
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        return Box(min(p), max(p))._out()

    __rmul__ = __mul__

    def __truediv__(self, other: "Box | float") -> "Box":
        o = _box(other)
        if o.lo <= 0 <= o.hi:
            return Box(-math.inf, math.inf)
        return self * Box(1 / o.hi, 1 / o.lo)._out()

    def power(self, p: float) -> "Box":
        """``x**p`` for ``x >= 0`` (``x > 0`` when ``p < 0``): monotone there."""
        if self.lo < 0 or (p < 0 and self.lo <= 0):
            return Box(-math.inf, math.inf)
        ends = (self.lo**p, self.hi**p)
        return Box(min(ends), max(ends))._out()

    def clip_below(self, floor: float) -> "Box":
        """``max(floor, x)``."""
        return Box(max(floor, self.lo), max(floor, self.hi))

    def hull(self, other: "Box") -> "Box":
        return Box(min(self.lo, other.lo), max(self.hi, other.hi))

    def magnitude(self) -> float:
        """The largest ``|x|`` in the box."""
        return max(abs(self.lo), abs(self.hi))


def _box(x: "Box | float") -> Box:
    return x if isinstance(x, Box) else Box(float(x), float(x))
