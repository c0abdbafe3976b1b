"""An open road: a platoon behind a free head vehicle (after Mousavi et al. 2022)."""

from __future__ import annotations

from typing import Sequence

import control
import numpy as np
from numpy.typing import NDArray

from ._blocks import labels
from .car_following import CarFollowingModel
from .drivers import renamed_model
from .road import Road

__all__ = ["OpenRoad"]


class OpenRoad(Road):
    """``n`` car-following vehicles behind a head vehicle; the vehicles `guided` are guided.

    Vehicle 1 follows the head vehicle, whose velocity error ``v~0`` enters
    as a disturbance (the last input of ``plant(disturbance=True)``); the
    state is ``x = [s~1, v~1, ..., s~n, v~n]``.

    No reduction is needed: the head vehicle moves freely, so the spacings
    have no fixed sum. ``A`` is block lower-triangular, the unguided blocks
    ``D1`` are Hurwitz and the guided block is controllable through ``B1``,
    so the full plant is stabilisable and no eigenvalue is stuck at 0.

    :meth:`h2_controller` is the LQR gain of this plant with the paper's
    weights: with the whole state measured it is also the H2-optimal gain
    from the head's velocity (or any disturbance) to
    ``z = [Q^(1/2) x; R^(1/2) u]``. :mod:`traffic.waves` measures what it does
    to a braking head's wave, and :func:`traffic.simulate` drives the
    platoon behind a head velocity profile.

    Parameters
    ----------
    n : int
        Number of following vehicles, >= 2.
    spacing : float
        Equilibrium spacing (m); must lie in the model's spacing range (the
        OVM's ``(s_st, s_go)``). With a driver per vehicle: the mean spacing
        of their common equilibrium.
    guided : int or sequence of int
        Positions of the guided vehicles, 1 (right behind the head) to n.
    model : car-following model or sequence of them, optional
        As on :class:`RingRoad` (the paper's :class:`~traffic.OVM` by default).
    guidance : {"acceleration", "velocity"}
    ovm : optional
        The old name of `model`.
    action_step : float, optional
        The human drivers' decision interval (s; :class:`~traffic.road.Road`); None: continuous.
    """

    closed = False

    def __init__(self, n: int = 20, spacing: float = 20.0, guided: int | Sequence[int] = 1,
                 model: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                 guidance: str = "acceleration", *,
                 ovm: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                 action_step: float | None = None):
        super().__init__(n, spacing, renamed_model(model, ovm), guidance, guided, action_step)
        self.length = float(np.sum(self.spacings))

    def replace(self, *, guided: int | Sequence[int] | None = None,
                model: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                ovm: CarFollowingModel | Sequence[CarFollowingModel] | None = None) -> "OpenRoad":
        """The same open road with other guided vehicles or drivers (:meth:`Road.replace`).

        Parameters
        ----------
        guided : int or sequence of int, optional
        model : car-following model or sequence of them, optional
        ovm : optional
            The old name of `model`.

        Returns
        -------
        OpenRoad
        """
        model = renamed_model(model, ovm, self.model)
        return OpenRoad(self.n, self._spacing, self.guided if guided is None else guided, model, self.guidance,
                        action_step=self.action_step)

    def __repr__(self) -> str:
        guided = self.guided[0] if self.ninputs == 1 else list(self.guided)
        return (f"OpenRoad(n={self.n}, spacing={self._spacing}, guided={guided}, "
                f"model={self._drivers_repr()}, guidance={self.guidance!r}{self._action_repr()})")

    def _matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        A, B, lead = self._chain()
        # The head's velocity error drives vehicle 1 as its leader would.
        W = np.zeros((2 * self.n, 1))
        W[0:2] = lead[:, 1:2]
        return A, B, W

    def plant(self, reduced: bool = False, disturbance: bool = False) -> control.StateSpace:
        """Linearised plant.

        Parameters
        ----------
        reduced : bool, optional
            Accepted for a uniform interface; changes nothing (no invariant).
        disturbance : bool, optional
            Add the head vehicle's velocity error as a last input: ``[u, v~0]``.

        Returns
        -------
        control.StateSpace
        """
        A, B, W = self._matrices()
        names = labels(self.n)
        inputs = self._inputs()
        if disturbance:
            B, inputs = np.hstack([B, W]), inputs + ["v~0"]
        N = A.shape[0]
        return control.ss(A, B, np.eye(N), np.zeros((N, B.shape[1])), states=names, inputs=inputs, outputs=names)
