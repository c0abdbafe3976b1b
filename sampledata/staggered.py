"""Inputs held on their own clocks: groups of inputs updated one after another, in a fixed cyclic order.

The plant ``x' = A x + B u`` is under the static gain ``u = -K x``, but group
``i`` of the inputs (say, one guided driver's instruction) is refreshed on its
own: at its update ``u_(g_i) <- -K_(g_i) x`` while the other inputs keep their
held values. Between updates the sampled state is ``z = (x, u)`` (``n + m``
entries); an update of group ``i`` is the jump ``z -> J_i z`` and the ``h``
seconds until the next update are ``z -> F(h) z``, ``F(h) = e^{Abar h}``,
``Abar = [[A, B], [0, 0]]``. One cycle through the groups, with the gap
``h_i`` after group ``i``'s update, maps

    z -> F(h_p) J_p ... F(h_1) J_1 z.

*Staggered periodic updates*: every group refreshed every ``T`` seconds,
group ``i`` at the phase ``o_i T`` (``0 <= o_1 <= ... <= o_p < 1``), so the
gaps are ``(o_(i+1) - o_i) T`` and ``(1 + o_1 - o_p) T``. Equal phases are the
synchronous loop (with ``u`` as extra, forgotten states). A
:class:`StaggeredLoop` is a :class:`~sampledata.HeldLoop` whose hold is the
period ``T``: its augmented matrix is block diagonal with ``Abar`` times each
gap's fraction of the period, so the exponential at ``T`` holds every gap's
``F`` and obeys the semigroup law, and :func:`~sampledata.spectral_radius`,
:func:`~sampledata.stability_map` and :func:`~sampledata.periodic_hold_limit`
give the exact staggered answer unchanged.

For aperiodic updates in the cyclic order, with every gap in
``[shortest, delta]``, :func:`sampledata.staggered_certificate` finds one
Lyapunov matrix per phase of the cycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidValueError
from .loop import HeldLoop, hold_exponential
from .system import SampledDataSystem
from .validation import as_positive, as_real_array

__all__ = ["StaggeredLoop"]


def input_groups(groups: Sequence[Sequence[int]] | None, m: int) -> tuple[tuple[int, ...], ...]:
    """`groups` validated as a partition of the input indices ``0..m-1`` (one group per input by default)."""
    if groups is None:
        return tuple((i,) for i in range(m))
    out = []
    for i, g in enumerate(groups):
        items = [g] if isinstance(g, (int, np.integer)) else list(g)
        if not items or not all(isinstance(j, (int, np.integer)) and 0 <= j < m for j in items):
            raise InvalidValueError(f"groups[{i}] must be input indices in [0, ninputs={m}); got {g!r}")
        out.append(tuple(int(j) for j in items))
    flat = sorted(j for g in out for j in g)
    if flat != list(range(m)):
        raise InvalidValueError(f"groups must hold every input index 0..{m - 1} exactly once; got {groups!r}")
    return tuple(out)


def held_flow_matrix(A: NDArray[np.float64], B: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Abar = [[A, B], [0, 0]]``: the sampled state ``(x, u)`` between updates, the inputs held."""
    n, m = B.shape
    out = np.zeros((n + m, n + m))
    out[:n, :n], out[:n, n:] = A, B
    return out


def update_jump(K: NDArray[np.float64], inputs: Sequence[int]) -> NDArray[np.float64]:
    """``J``: the `inputs` refreshed, ``u_j <- -K_j x``, the other inputs kept."""
    m, n = K.shape
    J = np.eye(n + m)
    for j in inputs:
        J[n + j, :] = 0.0
        J[n + j, :n] = -K[j]
    return J


class InputGroups:
    """What a loop whose groups of inputs are refreshed on their own shares: its sizes (plant, inputs, groups)."""

    system: SampledDataSystem
    B: NDArray[np.float64]
    groups: tuple[tuple[int, ...], ...]

    @property
    def nstates(self) -> int:
        """``n + m``: the plant's state and every held input."""
        return self.system.nstates + self.ninputs

    @property
    def ninputs(self) -> int:
        """The plant's inputs."""
        return self.B.shape[1]

    @property
    def ngroups(self) -> int:
        """Groups of inputs, each refreshed on its own."""
        return len(self.groups)


@dataclass(frozen=True, init=False, eq=False)
class StaggeredLoop(InputGroups, HeldLoop):
    """A static gain whose groups of inputs are refreshed one after another, each on its own clock.

    Parameters
    ----------
    system : SampledDataSystem
        The plant and the gain ``u = -K x`` (built from a plant and a gain).
    phases : array_like, shape (ngroups,), optional
        When each group is refreshed within a period, as fractions in
        ``[0, 1)``; the groups are updated in the order of their phases.
        Evenly staggered (``i / ngroups``) by default.
    groups : sequence of sequence of int, optional
        The input indices refreshed together; one group per input by default.

    Attributes
    ----------
    system : SampledDataSystem
    A, B, K : ndarray
        The plant and the gain.
    phases : tuple of float
        Non-decreasing.
    groups : tuple of tuple of int
        In the cyclic order of their updates.
    fractions : tuple of float
        Each gap's fraction of the period; the last closes the cycle.

    Examples
    --------
    >>> import control, sampledata as sd
    >>> plant = control.ss([[0, 1], [0, -0.1]], [[1, 0], [0, 1]], [[1, 0], [0, 1]], 0)
    >>> loop = sd.StaggeredLoop(sd.SampledDataSystem(plant, [[1, 0], [0, 1]]), phases=[0, 0.5])
    >>> loop.fractions
    (0.5, 0.5)
    """

    system: SampledDataSystem
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    K: NDArray[np.float64]
    phases: tuple[float, ...]
    groups: tuple[tuple[int, ...], ...]
    fractions: tuple[float, ...]

    def __init__(self, system: SampledDataSystem, phases: ArrayLike | None = None,
                 groups: Sequence[Sequence[int]] | None = None) -> None:
        if not isinstance(system, SampledDataSystem):
            raise InvalidValueError(f"system must be a sampledata.SampledDataSystem; got {type(system).__name__}")
        B, K = system.require_input_data("a staggered loop")
        grouped = input_groups(groups, B.shape[1])
        p = len(grouped)
        ph = np.arange(p) / p if phases is None else as_real_array(phases, "phases")
        if ph.shape != (p,) or np.any(ph < 0) or np.any(ph >= 1):
            raise InvalidValueError(f"phases must be {p} fractions of the period in [0, 1), one per group; "
                                    f"got {phases!r}")
        order = np.argsort(ph, kind="stable")
        ph = ph[order]
        gaps = np.append(np.diff(ph), 1.0 + ph[0] - ph[-1])
        for name, value in (("system", system), ("A", system.A), ("B", B), ("K", K),
                            ("phases", tuple(float(x) for x in ph)),
                            ("groups", tuple(grouped[i] for i in order)),
                            ("fractions", tuple(float(g) for g in gaps))):
            object.__setattr__(self, name, value)

    @property
    def Abar(self) -> NDArray[np.float64]:
        """``[[A, B], [0, 0]]``: the held inputs do not change between updates."""
        return held_flow_matrix(self.A, self.B)

    def jump(self, i: int) -> NDArray[np.float64]:
        """``J_i``: the update of group `i` (in the cyclic order), ``u_(g_i) <- -K_(g_i) x``.

        Parameters
        ----------
        i : int
            Index of the group in :attr:`groups`.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        return update_jump(self.K, self.groups[i])

    def event_map(self, i: int, h: float) -> NDArray[np.float64]:
        """``F(h) J_i``: group `i`'s update and the `h` seconds until the next one.

        Parameters
        ----------
        i : int
            Index of the group in :attr:`groups`.
        h : float
            The gap, >= 0.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        h = as_positive(h, "h", allow_zero=True)
        return scipy.linalg.expm(self.Abar * h) @ self.jump(i)

    def cycle_map(self, gaps: ArrayLike) -> NDArray[np.float64]:
        """One cycle of updates with the given gaps: ``F(h_p) J_p ... F(h_1) J_1``.

        Parameters
        ----------
        gaps : array_like, shape (ngroups,)
            ``h_i`` after group ``i``'s update, each >= 0.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        h = as_real_array(gaps, "gaps")
        if h.shape != (self.ngroups,) or np.any(h < 0):
            raise InvalidValueError(f"gaps must be {self.ngroups} times >= 0, one per group; got {gaps!r}")
        out = np.eye(self.nstates)
        for i, g in enumerate(h):
            out = self.event_map(i, float(g)) @ out
        return out

    def augmented(self) -> NDArray[np.float64]:
        """``Abar`` times each gap's fraction of the period, block diagonal (module notes).

        Returns
        -------
        ndarray, shape (ngroups nstates, ngroups nstates)
        """
        return scipy.linalg.block_diag(*[self.Abar * f for f in self.fractions])

    def phi_from_exp(self, E: NDArray[np.float64]) -> NDArray[np.float64]:
        """The cycle map of the period ``T`` from ``expm(augmented() T)``.

        Parameters
        ----------
        E : ndarray, shape (ngroups nstates, ngroups nstates)

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        N = self.nstates
        out = np.eye(N)
        for i in range(self.ngroups):
            out = E[i * N:(i + 1) * N, i * N:(i + 1) * N] @ self.jump(i) @ out
        return out

    def lifted_matrix(self, h: float) -> NDArray[np.float64]:
        """The cycle map of the period `h`: every group refreshed once, at its phase.

        Parameters
        ----------
        h : float
            The period, > 0.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """
        return self.phi_from_exp(hold_exponential(self.augmented(), as_positive(h, "h")))

    def delayed_lifted_matrix(self, h: float, reaction_delay: float) -> NDArray[np.float64]:
        """Not defined: a staggered loop has no reaction delay.

        Parameters
        ----------
        h, reaction_delay : float

        Returns
        -------
        ndarray

        Raises
        ------
        InvalidValueError
            Always.
        """
        raise InvalidValueError("reaction_delay is not supported by a StaggeredLoop")

    def held_input(self, purpose: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Not defined: the held input is part of a staggered loop's state.

        Parameters
        ----------
        purpose : str

        Returns
        -------
        tuple of ndarray

        Raises
        ------
        InvalidValueError
            Always, naming `purpose`.
        """
        raise InvalidValueError(f"{purpose} is not available for a StaggeredLoop (its inputs are refreshed "
                                "one group at a time)")

    def closed_map(self, Phi: NDArray[np.float64], Gamma: NDArray[np.float64]) -> NDArray[np.float64]:
        """Not defined, as :meth:`held_input`.

        Parameters
        ----------
        Phi, Gamma : ndarray

        Returns
        -------
        ndarray

        Raises
        ------
        InvalidValueError
            Always.
        """
        return self.held_input("the closed map of one hold")[0]

    def time_unit(self) -> float:
        """The synchronous loop's time unit.

        Returns
        -------
        float
        """
        return self.system.time_unit()

    def continuous_eigenvalues(self) -> NDArray[np.complex128] | None:
        """Eigenvalues of ``A - B K``: the limit of a vanishing period, staggered or not.

        Returns
        -------
        ndarray
        """
        return self.system.continuous_eigenvalues()
