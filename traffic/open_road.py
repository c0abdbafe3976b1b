"""An open road: a platoon behind a free head vehicle (after Mousavi et al. 2022)."""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import NDArray

from sampledata.errors import InvalidValueError

from ._blocks import labels
from .ovm import OVM
from .road import Road

__all__ = ["OpenRoad"]


class OpenRoad(Road):
    """``n`` OVM vehicles behind a head vehicle; vehicle `guided` is guided.

    Vehicle 1 follows the head vehicle, whose velocity error ``v~0`` enters
    as a disturbance (the second input of ``plant(disturbance=True)``); the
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
        Equilibrium spacing (m); must lie in ``(s_st, s_go)``.
    guided : int
        Position of the guided vehicle, 1 (right behind the head) to n.
    ovm : OVM
    guidance : {"acceleration", "velocity"}
    """

    def __init__(self, n: int = 20, spacing: float = 20.0, guided: int = 1, ovm: OVM = OVM(),
                 guidance: str = "acceleration"):
        super().__init__(n, spacing, ovm, guidance)
        if not isinstance(guided, (int, np.integer)) or not 1 <= guided <= self.n:
            raise InvalidValueError(f"guided must be an integer in [1, n={self.n}]; got {guided!r}")
        self.guided = int(guided)

    def __repr__(self) -> str:
        return (f"OpenRoad(n={self.n}, spacing={self._spacing}, guided={self.guided}, "
                f"ovm={self.ovm!r}, guidance={self.guidance!r})")

    def _matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        n, N, g = self.n, 2 * self.n, self.guided - 1
        D1, D2, C1, C2, B1 = self._blocks()
        A = np.zeros((N, N))
        B = np.zeros((N, 1))
        for i in range(n):
            diag, sub = (C1, C2) if i == g else (D1, D2)
            A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = diag
            if i > 0:
                A[2 * i:2 * i + 2, 2 * i - 2:2 * i] = sub
        B[2 * g:2 * g + 2] = B1
        # The head's velocity error drives vehicle 1 as its leader would.
        head = (C2 if g == 0 else D2)[:, 1:2]
        W = np.zeros((N, 1))
        W[0:2] = head
        return A, B, W

    def plant(self, reduced: bool = False, disturbance: bool = False) -> control.StateSpace:
        """Linearised plant.

        Parameters
        ----------
        reduced : bool, optional
            Accepted for a uniform interface; changes nothing (no invariant).
        disturbance : bool, optional
            Add the head vehicle's velocity error as a second input: ``[u, v~0]``.

        Returns
        -------
        control.StateSpace
        """
        A, B, W = self._matrices()
        names = labels(self.n)
        inputs = ["u"]
        if disturbance:
            B, inputs = np.hstack([B, W]), ["u", "v~0"]
        N = A.shape[0]
        return control.ss(A, B, np.eye(N), np.zeros((N, B.shape[1])), states=names, inputs=inputs, outputs=names)
