"""Inputs held on clocks of their own periods: each group of inputs refreshed every ``T_i`` seconds at its phase.

The plant ``x' = A x + B u`` is under the static gain ``u = -K x``, its inputs
split into groups; group ``i`` is refreshed (``u_(g_i) <- -K_(g_i) x``) at the
times ``o_i + k T_i`` and held in between. With the sampled state
``z = (x, u)`` of :mod:`sampledata.staggered` (an update of the groups ``S``
is the jump ``J_S``, a gap ``h`` the flow ``F(h) = e^{Abar h}``), periods and
phases that are multiples of one `step` repeat after the hyperperiod
``L = lcm(T_i)``:

    z(t + L) = Phi z(t),   Phi = F(h_r) J_(S_r) ... F(h_1) J_(S_1),

the product over the update instants ``0 <= t_1 < ... < t_r < L`` (``S_j``
the groups refreshed together at ``t_j``, ``h_j`` the gap to the next). The
sampled state obeys a periodic linear system, so the loop is exponentially
stable exactly when ``rho(Phi) < 1`` (Floquet); ``rho(Phi)**(1 / L)`` is the
decay per second.

An application: human drivers who decide every ``T`` seconds (each one's
linearised car-following law the gain of its channel, its acceleration held
between decisions) beside a guided driver's instruction held ``Delta``. A
:class:`~sampledata.StaggeredLoop` is the case of one period, its groups at
the phases ``o_i T`` (the jumps and the flow are shared with it).

:func:`multirate_periodic_limit` scans one group's period on the step grid, the
others fixed, for the first that loses stability (stability need not be
monotone in a period: the scan reports where it is first lost).

Imports: numpy, scipy and the package's loops; no solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ._blas import one_blas_thread
from .errors import InvalidValueError, MapOverflowError
from .exact import periodic_hold_limit
from .results import AnswerKind, Result
from .staggered import InputGroups, held_flow_matrix, input_groups, update_jump
from .system import SampledDataSystem
from .validation import as_count, as_positive, as_real_array

__all__ = ["MultirateLoop", "MultiratePeriodicLimit", "multirate_periodic_limit"]

#: Periods up to this many steps a hyperperiod may span (the product of events stays short).
MAX_HYPERPERIOD = 10**6


def grid_steps(value: float, step: float, name: str, *, allow_zero: bool = False, grid: str = "step") -> int:
    """`value` as a whole number of steps, or an error naming `name` (and the grid as `grid`)."""
    k = round(value / step)
    if abs(value - k * step) > 1e-9 * max(step, abs(value)) or k < (0 if allow_zero else 1):
        kind = "a multiple >= 0" if allow_zero else "a positive multiple"
        raise InvalidValueError(f"{name} must be {kind} of {grid}={step:g}; got {value!r}")
    return int(k)


@dataclass(frozen=True, init=False, eq=False)
class MultirateLoop(InputGroups):
    """A static gain whose groups of inputs are refreshed on clocks of their own periods (module notes).

    Parameters
    ----------
    system : SampledDataSystem
        The plant and the gain ``u = -K x`` of every input.
    periods : array_like, shape (ngroups,)
        Each group's period (s), a positive multiple of `step`.
    groups : sequence of sequence of int, optional
        The input indices refreshed together; one group per input by default.
    phases : array_like, shape (ngroups,), optional
        Each group's first update (s), a multiple of `step` in ``[0, period)``;
        0 by default (every group refreshed at ``t = 0``).
    step : float
        The grid of every period and phase (s), > 0: a simulator's step.

    Attributes
    ----------
    system : SampledDataSystem
    A, B, K : ndarray
    groups : tuple of tuple of int
    periods, phases : tuple of float
        In seconds.
    step : float

    Examples
    --------
    >>> import control, sampledata as sd
    >>> plant = control.ss([[0, 1], [0, -0.1]], [[1, 0], [0, 1]], [[1, 0], [0, 1]], 0)
    >>> loop = sd.MultirateLoop(sd.SampledDataSystem(plant, [[1, 0], [0, 1]]), periods=[0.2, 0.3], step=0.1)
    >>> round(loop.hyperperiod, 6)
    0.6
    """

    system: SampledDataSystem
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    K: NDArray[np.float64]
    groups: tuple[tuple[int, ...], ...]
    periods: tuple[float, ...]
    phases: tuple[float, ...]
    step: float
    _ticks: tuple[tuple[int, int], ...] = field(repr=False)

    def __init__(self, system: SampledDataSystem, periods: ArrayLike, groups: Sequence[Sequence[int]] | None = None,
                 phases: ArrayLike | None = None, *, step: float) -> None:
        if not isinstance(system, SampledDataSystem):
            raise InvalidValueError(f"system must be a sampledata.SampledDataSystem; got {type(system).__name__}")
        B, K = system.require_input_data("a multirate loop")
        grouped = input_groups(groups, B.shape[1])
        p = len(grouped)
        step = as_positive(step, "step")
        T = as_real_array(periods, "periods")
        if T.shape != (p,):
            raise InvalidValueError(f"periods must be {p} periods (s), one per group; got shape {T.shape}")
        o = np.zeros(p) if phases is None else as_real_array(phases, "phases")
        if o.shape != (p,):
            raise InvalidValueError(f"phases must be {p} times (s), one per group; got shape {o.shape}")
        ticks = []
        for i in range(p):
            period = grid_steps(float(T[i]), step, f"periods[{i}]")
            phase = grid_steps(float(o[i]), step, f"phases[{i}]", allow_zero=True)
            if phase >= period:
                raise InvalidValueError(f"phases[{i}] must be below its period {T[i]:g}; got {o[i]:g}")
            ticks.append((period, phase))
        if math.lcm(*(t for t, _ in ticks)) > MAX_HYPERPERIOD:
            raise InvalidValueError(f"the periods {tuple(float(t) for t in T)} repeat only after more than "
                                    f"{MAX_HYPERPERIOD} steps of {step:g}: choose a coarser step or rounder periods")
        for name, value in (("system", system), ("A", system.A), ("B", B), ("K", K), ("groups", grouped),
                            ("periods", tuple(t * step for t, _ in ticks)),
                            ("phases", tuple(o_ * step for _, o_ in ticks)), ("step", step),
                            ("_ticks", tuple(ticks))):
            object.__setattr__(self, name, value)

    @property
    def hyperperiod(self) -> float:
        """``L = lcm(T_i)`` (s): after it the updates repeat."""
        return self.clock_steps(range(self.ngroups)) * self.step

    def with_period(self, group: int, period: float) -> "MultirateLoop":
        """The same loop with group `group` refreshed every `period` seconds from its phase (0 if it no longer fits).

        Parameters
        ----------
        group : int
            Index into :attr:`groups`.
        period : float
            A positive multiple of :attr:`step`.

        Returns
        -------
        MultirateLoop
        """
        if not (isinstance(group, (int, np.integer)) and 0 <= group < self.ngroups):
            raise InvalidValueError(f"group must be an index in [0, ngroups={self.ngroups}); got {group!r}")
        periods, phases = list(self.periods), list(self.phases)
        periods[group] = period
        phases[group] = phases[group] if phases[group] < period else 0.0
        return MultirateLoop(self.system, periods, self.groups, phases, step=self.step)

    def clock_steps(self, groups: Sequence[int]) -> int:
        """The steps after which the clocks of `groups` repeat (1 for none).

        Parameters
        ----------
        groups : sequence of int
            Indices into :attr:`groups`.

        Returns
        -------
        int
        """
        return math.lcm(*(self._ticks[i][0] for i in groups)) if groups else 1

    def due(self, tick: int, groups: Sequence[int]) -> list[int]:
        """Those of `groups` refreshed at step `tick`.

        Parameters
        ----------
        tick : int
            Steps from 0.
        groups : sequence of int
            Indices into :attr:`groups`.

        Returns
        -------
        list of int
        """
        return [i for i in groups if (tick - self._ticks[i][1]) % self._ticks[i][0] == 0]

    def events(self) -> list[tuple[int, tuple[int, ...]]]:
        """The update instants of one hyperperiod: ``(gap to the next, in steps; groups refreshed)``.

        Returns
        -------
        list of (int, tuple of int)
            In time order from the first update at or after 0; the gaps add up to the hyperperiod.
        """
        L = self.clock_steps(range(self.ngroups))
        at: dict[int, list[int]] = {}
        for i, (period, phase) in enumerate(self._ticks):
            for k in range(phase, L, period):
                at.setdefault(k, []).append(i)
        times = sorted(at)
        gaps = np.diff(times + [times[0] + L])
        return [(int(g), tuple(at[t])) for g, t in zip(gaps, times)]

    def jump(self, refreshed: Sequence[int]) -> NDArray[np.float64]:
        """``J_S``: the groups `refreshed` updated at one instant.

        Parameters
        ----------
        refreshed : sequence of int
            Indices into :attr:`groups`.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        return update_jump(self.K, [j for i in refreshed for j in self.groups[i]])

    def lifted_matrix(self) -> NDArray[np.float64]:
        """``Phi``: the sampled state ``(x, u)`` over one hyperperiod from the first update (module notes).

        Returns
        -------
        ndarray, shape (nstates, nstates)

        Raises
        ------
        MapOverflowError
            If a flow's exponential is not finite.
        """
        Abar = held_flow_matrix(self.A, self.B)
        flows: dict[int, NDArray[np.float64]] = {}
        jumps: dict[tuple[int, ...], NDArray[np.float64]] = {}
        out = np.eye(self.nstates)
        for gap, refreshed in self.events():
            if gap not in flows:
                with np.errstate(over="ignore", invalid="ignore"):
                    flows[gap] = scipy.linalg.expm(Abar * (gap * self.step))
                if not np.all(np.isfinite(flows[gap])):
                    raise MapOverflowError(f"the flow over {gap * self.step:g} s overflows in floating point: the "
                                           "periods are far beyond the loop's time scale")
            if refreshed not in jumps:
                jumps[refreshed] = self.jump(refreshed)
            out = flows[gap] @ (jumps[refreshed] @ out)
        return out

    def spectral_radius(self) -> float:
        """``rho(Phi)``: below 1 exactly when the loop is exponentially stable.

        Returns
        -------
        float
        """
        return float(np.max(np.abs(np.linalg.eigvals(self.lifted_matrix()))))


@dataclass(frozen=True, repr=False)
class MultiratePeriodicLimit(Result):
    """The exact limit of one group's period, the others' fixed (:func:`multirate_periodic_limit`).

    Attributes
    ----------
    delta : float
        The longest period on the grid up to which every one is stable (s);
        0 when the first is not.
    group : int
        The group whose period was scanned.
    holds, radii : ndarray
        Every period scanned (s) and ``rho(Phi)`` at it: the evidence.
    bounded : bool
        True when no period up to the scan's top lost stability (`delta` is then that top).
    loop : MultirateLoop
        The loop scanned (its `group` period is the scan's).
    """

    delta: float
    group: int
    holds: NDArray[np.float64]
    radii: NDArray[np.float64]
    bounded: bool
    loop: MultirateLoop

    @property
    def kind(self) -> AnswerKind:
        """Exact: spectral radii of the lifted maps."""
        return AnswerKind.EXACT

    def __float__(self) -> float:
        return self.delta

    def summary(self) -> str:
        """The limit, the grid and the first unstable period.

        Returns
        -------
        str
        """
        others = ", ".join(f"{t:g} s" for i, t in enumerate(self.loop.periods) if i != self.group) or "none"
        tail = ("no loss of stability up to the scan's top" if self.bounded
                else f"rho = {self.radii[-1]:.4f} at {self.holds[-1]:.4g} s")
        return (f"MultiratePeriodicLimit: group {self.group} stable for every period up to {self.delta:.4g} s on the "
                f"grid of {self.loop.step:g} s (exact, lifted map over the hyperperiod); {tail}; the other groups' "
                f"periods: {others}")


@one_blas_thread
def multirate_periodic_limit(loop: MultirateLoop, group: int, *, upper: float | None = None,
                         max_scans: int = 2000) -> MultiratePeriodicLimit:
    """The longest period of `group` on the step grid up to which the loop is stable, the others' periods fixed.

    Parameters
    ----------
    loop : MultirateLoop
    group : int
        The group whose period is scanned (say, the guided driver's instruction).
    upper : float, optional
        Top of the scan (s); by default four times the periodic limit of
        `group` held alone, every other input continuous (at least ten steps).
    max_scans : int, optional
        Periods evaluated at most; the scan's top is lowered to fit.

    Returns
    -------
    MultiratePeriodicLimit
    """
    if not isinstance(loop, MultirateLoop):
        raise InvalidValueError(f"loop must be a sampledata.MultirateLoop; got {type(loop).__name__}")
    if not (isinstance(group, (int, np.integer)) and 0 <= group < loop.ngroups):
        raise InvalidValueError(f"group must be an index in [0, ngroups={loop.ngroups}); got {group!r}")
    max_scans = as_count(max_scans, "max_scans", 1)
    if upper is None:
        alone = float(periodic_hold_limit(_alone(loop, group)))
        upper = 4.0 * alone if math.isfinite(alone) and alone > 0 else 10 * loop.step
    upper = as_positive(upper, "upper")
    top = min(max(10, int(upper / loop.step + 1e-9)), max_scans)
    holds, radii = [], []
    for k in range(1, top + 1):
        h = k * loop.step
        try:
            r = loop.with_period(group, h).spectral_radius()
        except MapOverflowError:
            r = math.inf
        holds.append(h)
        radii.append(r)
        if not r < 1:
            break
    stable = [h for h, r in zip(holds, radii) if r < 1]
    bounded = radii[-1] < 1
    return MultiratePeriodicLimit(stable[-1] if stable else 0.0, int(group), np.array(holds), np.array(radii), bounded,
                              loop.with_period(group, holds[-1]))


def _alone(loop: MultirateLoop, group: int) -> SampledDataSystem:
    """Group `group` held, every other input fed back continuously."""
    inputs = list(loop.groups[group])
    rest = [j for j in range(loop.ninputs) if j not in inputs]
    A = loop.A - loop.B[:, rest] @ loop.K[rest]
    n = A.shape[0]
    plant = control.ss(A, loop.B[:, inputs], np.eye(n), np.zeros((n, len(inputs))))
    return SampledDataSystem(plant, loop.K[inputs])
