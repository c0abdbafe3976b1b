"""The single-lane ring road of Zheng et al. (2020) with one or several guided vehicles."""

from __future__ import annotations

from typing import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.validation import as_matrix, as_positive

from ._blocks import labels
from .car_following import CarFollowingModel
from .drivers import renamed_model
from .road import Road

__all__ = ["RingRoad"]


class RingRoad(Road):
    """``n`` vehicles on a ring of circumference `length`; vehicle 1 (or the vehicles `guided`) guided.

    The state is ``x = [s~1, v~1, ..., s~n, v~n]`` (spacing and velocity
    errors); vehicle ``i`` follows ``i - 1`` and vehicle 1 follows vehicle n.

    Parameters
    ----------
    n : int
        Number of vehicles, >= 2.
    length : float
        Circumference (m); the mean equilibrium spacing is ``length / n``.
    model : car-following model or sequence of them, optional
        The drivers (the paper's :class:`~traffic.OVM` by default; :class:`~traffic.IDM`,
        :class:`~traffic.FVDM`), alike or one per vehicle (their spacings then
        differ: :func:`traffic.drivers.common_equilibrium`).
    guidance : {"acceleration", "velocity"}
        What the held instruction sets: the guided vehicle's acceleration, or
        its desired velocity (the paper's C1, C2, B1 for velocity guidance).
    guided : int or sequence of int, optional
        The guided vehicles, one input each (vehicle 1 by default).
    ovm : optional
        The old name of `model`.
    action_step : float, optional
        The human drivers' decision interval (s; :class:`~traffic.road.Road`); None: continuous.

    Notes
    -----
    Reduced coordinates: the spacings sum to the circumference, so
    ``s~1 + ... + s~n`` is invariant: the full closed loop always has an eigenvalue 0 and neither the H2 SDP,
    the LK LMIs nor LQR is feasible in full coordinates. ``plant(reduced=True)``
    eliminates ``s~1 = -(s~2 + ... + s~n)`` (the paper's ``A^dagger``), giving
    2n - 1 states ``z = [v~1, s~2, v~2, ..., s~n, v~n]`` with ``x = T z`` on the
    invariant subspace and ``z = S x``.
    """

    closed = True

    def __init__(self, n: int = 20, length: float = 400.0,
                 model: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                 guidance: str = "acceleration", guided: int | Sequence[int] = 1, *,
                 ovm: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                 action_step: float | None = None):
        self.length = as_positive(length, "length")
        super().__init__(n, self.length / n if isinstance(n, (int, np.integer)) and n > 0 else 1.0,
                         renamed_model(model, ovm), guidance, guided, action_step)

    def replace(self, *, guided: int | Sequence[int] | None = None,
                model: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                ovm: CarFollowingModel | Sequence[CarFollowingModel] | None = None) -> "RingRoad":
        """The same ring with other guided vehicles or drivers (:meth:`Road.replace`).

        Parameters
        ----------
        guided : int or sequence of int, optional
        model : car-following model or sequence of them, optional
        ovm : optional
            The old name of `model`.

        Returns
        -------
        RingRoad
        """
        model = renamed_model(model, ovm, self.model)
        return RingRoad(self.n, self.length, model, self.guidance, self.guided if guided is None else guided,
                        action_step=self.action_step)

    def __repr__(self) -> str:
        guided = "" if self.guided == (1,) else f", guided={list(self.guided)}"
        return (f"RingRoad(n={self.n}, length={self.length}, model={self._drivers_repr()}, "
                f"guidance={self.guidance!r}{guided}{self._action_repr()})")

    def _full(self):
        A, B, lead = self._chain()
        A[0:2, -2:] = lead  # vehicle 1 follows vehicle n
        return A, B

    @property
    def T(self) -> NDArray[np.float64]:
        """``x = T z``: reduced to full coordinates (2n x 2n-1)."""
        N = 2 * self.n
        T = np.zeros((N, N - 1))
        T[0, 1::2] = -1.0
        T[1:, :] = np.eye(N - 1)
        return T

    @property
    def S(self) -> NDArray[np.float64]:
        """``z = S x``: full to reduced coordinates (drops s~1)."""
        return np.eye(2 * self.n)[1:]

    def plant(self, reduced: bool = False) -> control.StateSpace:
        """Linearised plant ``x' = A x + B u`` with labelled states (state output).

        Parameters
        ----------
        reduced : bool, optional
            Without ``s~1`` (the invariant ``sum s~i = 0`` removed).

        Returns
        -------
        control.StateSpace
        """
        A, B = self._full()
        names = labels(self.n)
        if reduced:
            A, B, names = self.S @ A @ self.T, self.S @ B, names[1:]
        N = A.shape[0]
        return control.ss(A, B, np.eye(N), np.zeros((N, B.shape[1])), states=names, inputs=self._inputs(),
                          outputs=names)

    def reduced_gain(self, K: ArrayLike) -> NDArray[np.float64]:
        """The same feedback in reduced coordinates.

        Parameters
        ----------
        K : array_like, shape (ninputs, 2n)

        Returns
        -------
        ndarray, shape (ninputs, 2n - 1)
            ``K T``.
        """
        return self.check_gain(K) @ self.T

    def full_gain(self, K_reduced: ArrayLike) -> NDArray[np.float64]:
        """A reduced gain in full coordinates (zero weight on s~1).

        Parameters
        ----------
        K_reduced : array_like, shape (ninputs, 2n - 1)

        Returns
        -------
        ndarray, shape (ninputs, 2n)
            ``K_r S``.
        """
        Kr = as_matrix(K_reduced, "K_reduced", rows=self.ninputs, cols=2 * self.n - 1,
                       context=f"(ninputs, 2n-1) for n={self.n} and guided={list(self.guided)}")
        return Kr @ self.S

    def analysis_plant(self) -> control.StateSpace:
        """The reduced plant: the analyses need a loop without the ring's invariant.

        Returns
        -------
        control.StateSpace
        """
        return self.plant(reduced=True)

    def analysis_gain(self, K: ArrayLike) -> NDArray[np.float64]:
        """A full-coordinate gain in reduced coordinates (:meth:`reduced_gain`).

        Parameters
        ----------
        K : array_like, shape (ninputs, 2n)

        Returns
        -------
        ndarray, shape (ninputs, 2n - 1)
        """
        return self.reduced_gain(K)

    def rotation(self) -> NDArray[np.float64] | None:
        """The ring's symmetry from one guided vehicle to the next, on the staggered loop's ``(z, u)``.

        With alike drivers and guided vehicles evenly spaced, ``k = n / ninputs``
        apart, turning the ring by ``k`` vehicles and the inputs by one maps the
        evenly staggered cycle's phase ``i`` onto phase ``i + 1``
        (:func:`sampledata.staggered_certificate`'s `symmetry`).

        Returns
        -------
        ndarray, shape (2n - 1 + ninputs, same), or None
            None when the road has no such symmetry.
        """
        n, m = self.n, self.ninputs
        if not self.homogeneous or n % m or any(g != self.guided[0] + i * (n // m) for i, g in enumerate(self.guided)):
            return None
        k = n // m
        turn = np.roll(np.eye(2 * n), 2 * k, axis=0)  # vehicle j's state becomes vehicle j + k's
        R = np.zeros((2 * n - 1 + m, 2 * n - 1 + m))
        R[:2 * n - 1, :2 * n - 1] = self.S @ turn @ self.T
        R[2 * n - 1:, 2 * n - 1:] = np.roll(np.eye(m), 1, axis=0)
        return R

    def _analysis_weight(self, Q):
        # The cost x^T Q x on the invariant subspace is z^T (T^T Q T) z.
        return self.T.T @ Q @ self.T

    def _h2(self, Q, R, method):
        Kr = sd.h2_state_feedback(self.plant(reduced=True), self._analysis_weight(Q), R, method=method)
        return self.full_gain(Kr)
