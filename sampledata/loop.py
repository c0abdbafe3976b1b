"""What every held loop is: the base class of :class:`SampledDataSystem` and :class:`DigitalLoop`.

An analysis asks a loop for its lifted maps (with a reaction delay too), its
held input, its closed map from the plant's discretisation, its time unit,
the shortest hold it is analysed for, and whether it has an unstable
continuous loop; it never asks which class it is. A new kind of loop (random
holds, several asynchronously held inputs) subclasses :class:`HeldLoop`.
"""

from __future__ import annotations

import abc
from typing import Callable, ClassVar

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .errors import InvalidValueError, MapOverflowError
from .validation import as_positive

__all__ = ["HeldLoop"]

#: Most pending instructions (``reaction_delay / h``) a delayed lifted map may
#: hold: its size is ``nstates + (pending + 1) ninputs``.
MAX_PENDING = 1000


def augmented_matrix(A: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[[A, I], [0, 0]]``: its exponential at ``h`` holds ``e^{Ah}`` and ``int_0^h e^{As} ds``.

    Parameters
    ----------
    A : ndarray, shape (n, n)

    Returns
    -------
    ndarray, shape (2 n, 2 n)
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:] = A, np.eye(n)
    return M


def hold_exponential(M: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """``expm(M h)`` of an augmented matrix, or a clear error when it overflows.

    Parameters
    ----------
    M : ndarray, shape (k, k)
        An augmented matrix (:func:`augmented_matrix`).
    h : float
        Hold length, > 0.

    Returns
    -------
    ndarray, shape (k, k)

    Raises
    ------
    MapOverflowError
        If the exponential is not finite: the hold is far beyond the loop's time scale.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        E = scipy.linalg.expm(M * h)
    if not np.all(np.isfinite(E)):
        raise MapOverflowError(
            f"the lifted map of the hold h = {h:g} overflows in floating point (||A|| h = "
            f"{np.linalg.norm(M[: M.shape[0] // 2, : M.shape[0] // 2], 2) * h:.3g}): the hold is far beyond "
            "the loop's time scale")
    return E


def delayed_map(A: NDArray[np.float64], B: NDArray[np.float64], free: Callable, L: NDArray[np.float64], h: float,
                reaction_delay: float) -> NDArray[np.float64]:
    """The lifted map of a periodic hold whose instructions act `reaction_delay` late.

    The sampled state ``z`` has the plant's ``n`` states first; the
    instruction computed at ``t_k`` is ``u_k = L z_k``; `free` maps the plant's
    ``e^{Ah}`` to the part of ``z_{k+1}`` that does not involve the inputs
    (``e^{Ah}`` itself for static feedback, with the controller's rows for a
    digital loop). With ``sigma = d h + r`` (``0 <= r < h``) the map acts on
    ``z`` and the ``d + 1`` pending instructions (see
    :meth:`SampledDataSystem.delayed_lifted_matrix`).

    Parameters
    ----------
    A, B : ndarray
        The plant.
    free : callable
        ``free(e^{Ah})`` is the input-free map of ``z``.
    L : ndarray, shape (ninputs, nz)
        The instruction's gain.
    h, reaction_delay : float
        Hold and delay (``reaction_delay / h`` at most :data:`MAX_PENDING`).

    Returns
    -------
    ndarray, shape (nz + (d + 1) ninputs, same)
    """
    h = as_positive(h, "h")
    sigma = as_positive(reaction_delay, "reaction_delay", allow_zero=True)
    n, m, nz = A.shape[0], B.shape[1], L.shape[1]
    if sigma / h > MAX_PENDING:
        raise InvalidValueError(
            f"reaction_delay / h = {sigma:g} / {h:g} = {sigma / h:.3g} pending instructions; at most "
            f"MAX_PENDING = {MAX_PENDING} are supported (the lifted map would have "
            f"{nz} + ({sigma / h:.3g} + 1) * {m} states): use a longer hold or a shorter delay")
    d = int(np.floor(sigma / h + 1e-12))
    r = max(sigma - d * h, 0.0)
    M = augmented_matrix(A)
    E = hold_exponential(M, h)
    gamma_late = hold_exponential(M, h - r)[:n, n:]
    size = nz + (d + 1) * m
    Phi = np.zeros((size, size))
    Phi[:nz, :nz] = free(E[:n, :n])
    slot = lambda i: slice(nz + i * m, nz + (i + 1) * m)  # noqa: E731 - slot i holds u_{k-1-i}
    if d == 0:
        Phi[:n, :nz] += gamma_late @ B @ L
    else:
        Phi[:n, slot(d - 1)] = gamma_late @ B
    Phi[:n, slot(d)] = (E[:n, n:] - gamma_late) @ B
    Phi[slot(0), :nz] = L
    # the pending instructions shift down one slot: one identity block, not d of them
    Phi[nz + m:, nz:nz + d * m] = np.eye(d * m)
    return Phi


class HeldLoop(abc.ABC):
    """A continuous plant whose input is held constant between updates, with everything analyses need.

    Subclasses give the maps of their sampled state; the lifted map of a hold
    and the augmented matrix are common to all.

    Attributes
    ----------
    is_digital : bool
        True for a loop whose controller runs on its own clock (a
        :class:`~sampledata.DigitalLoop`): it has no continuous counterpart
        ``A + A1`` and is analysed from its :meth:`shortest_hold`.
    """

    A: NDArray[np.float64]
    is_digital: ClassVar[bool] = False

    @property
    @abc.abstractmethod
    def nstates(self) -> int:
        """States of the sampled loop."""

    def augmented(self) -> NDArray[np.float64]:
        """The plant's augmented matrix, whose exponential holds ``e^{Ah}`` and ``int_0^h e^{As} ds``.

        Returns
        -------
        ndarray, shape (2 n, 2 n)
            ``[[A, I], [0, 0]]`` for the plant's ``n`` states; it obeys the
            semigroup law in ``h``.
        """
        return augmented_matrix(self.A)

    @abc.abstractmethod
    def phi_from_exp(self, E: NDArray[np.float64]) -> NDArray[np.float64]:
        """The lifted map from the augmented exponential.

        Parameters
        ----------
        E : ndarray, shape (2 n, 2 n)
            ``expm(augmented() * h)``.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """

    def lifted_matrix(self, h: float) -> NDArray[np.float64]:
        """The lifted map of a hold: the sampled state ``z_k -> z_{k+1}``.

        Parameters
        ----------
        h : float
            Hold length, > 0.

        Returns
        -------
        ndarray, shape (nstates, nstates)

        Raises
        ------
        MapOverflowError
            If the map overflows in floating point.
        """
        h = as_positive(h, "h")
        return self.phi_from_exp(hold_exponential(self.augmented(), h))

    @abc.abstractmethod
    def delayed_lifted_matrix(self, h: float, reaction_delay: float) -> NDArray[np.float64]:
        """The lifted map of a periodic hold whose inputs act `reaction_delay` late.

        Parameters
        ----------
        h : float
            Hold length, > 0.
        reaction_delay : float
            Constant delay ``sigma >= 0``.

        Returns
        -------
        ndarray
            On the sampled state and the pending inputs.
        """

    @abc.abstractmethod
    def held_input(self, purpose: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The plant's input matrix and the map from the sampled state to the held input.

        Parameters
        ----------
        purpose : str
            What needs them, for an error message.

        Returns
        -------
        B : ndarray, shape (n, ninputs)
        L : ndarray, shape (ninputs, nstates)
            ``u_k = L z_k``.
        """

    @abc.abstractmethod
    def closed_map(self, Phi: NDArray[np.float64], Gamma: NDArray[np.float64]) -> NDArray[np.float64]:
        """The sampled loop's map from the plant's discretisation over one hold.

        Parameters
        ----------
        Phi, Gamma : ndarray
            ``e^{Ah}`` and ``(int_0^h e^{As} ds) B``.

        Returns
        -------
        ndarray, shape (nstates, nstates)
        """

    @abc.abstractmethod
    def time_unit(self) -> float:
        """The loop's own time scale: default grids and scans are relative to it.

        Returns
        -------
        float
            Seconds (or the user's unit of time).
        """

    def balanced(self) -> tuple["HeldLoop", NDArray[np.float64]]:
        """The loop in diagonally balanced coordinates, ``z = d * z_b`` (here: itself, ``d = 1``).

        Returns
        -------
        loop : HeldLoop
        d : ndarray, shape (nstates,)
        """
        return self, np.ones(self.nstates)

    def shortest_hold(self) -> float | None:
        """The hold an analysis starts from, when the loop has one of its own (None: arbitrarily short).

        Returns
        -------
        float or None
        """
        return None

    def continuous_eigenvalues(self) -> NDArray[np.complex128] | None:
        """Eigenvalues of the loop under continuous (unheld) feedback.

        Returns
        -------
        ndarray or None
            None for a loop that has no continuous counterpart (a digital
            controller with its own state), whose analyses start at
            :meth:`shortest_hold`.
        """
        return None

    def continuous_abscissa(self) -> float | None:
        """Largest real part of :meth:`continuous_eigenvalues`: negative when that loop is stable.

        Returns
        -------
        float or None
            None for a loop without a continuous counterpart.
        """
        eig = self.continuous_eigenvalues()
        return None if eig is None else float(eig.real.max())
