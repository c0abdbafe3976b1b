"""What every road shares: equilibrium checks, the H2 controller, sampled-data systems."""

from __future__ import annotations

import abc

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.validation import as_matrix, as_positive
from sampledata.errors import InvalidValueError

from ._blocks import GUIDANCE, blocks
from .ovm import OVM

__all__ = ["Road", "H2_CONVENTIONS"]

#: "code": Q = diag(gamma_s, gamma_v, ...), R = gamma_u, as in the code the
#: paper adopted (Zheng et al. 2020); it reproduces the paper's numbers (the
#: default ring's hold limit of about 1.66 s). "text": Q^(1/2) = diag(gamma),
#: R^(1/2) = gamma_u, as the paper's Eq. H2_param writes (about 3.1 s).
H2_CONVENTIONS = ("code", "text")


class Road(abc.ABC):
    """Base of :class:`RingRoad` and :class:`OpenRoad`: n OVM vehicles, one guided.

    Parameters
    ----------
    n : int
        Vehicles, >= 2.
    spacing : float
        Equilibrium spacing s* (m), inside ``(s_st, s_go)``.
    ovm : OVM
        The drivers' model.
    guidance : {"acceleration", "velocity"}
        What the held instruction sets.
    """

    def __init__(self, n: int, spacing: float, ovm: OVM, guidance: str) -> None:
        if not isinstance(n, (int, np.integer)) or n < 2:
            raise InvalidValueError(f"n must be an integer >= 2; got {n!r}")
        if not isinstance(ovm, OVM):
            raise InvalidValueError(f"ovm must be a traffic.OVM; got {type(ovm).__name__}")
        if guidance not in GUIDANCE:
            raise InvalidValueError(f"guidance must be one of {GUIDANCE}; got {guidance!r}")
        spacing = as_positive(spacing, "spacing")
        if not ovm.s_st < spacing < ovm.s_go:
            raise InvalidValueError(
                f"equilibrium spacing {spacing:.6g} m lies outside (s_st, s_go) = ({ovm.s_st}, {ovm.s_go}); "
                "there V'(s*) = 0 and the linearised drivers ignore spacing"
            )
        self.n, self.ovm, self.guidance, self._spacing = int(n), ovm, guidance, spacing

    @property
    def equilibrium(self) -> tuple[float, float]:
        """``(s*, v*)``: equilibrium spacing (m) and velocity ``V(s*)`` (m/s)."""
        return self._spacing, float(self.ovm.V(self._spacing))

    @property
    def string_stability(self) -> float:
        """OVM criterion ``alpha + 2 beta - 2 V'(s*)`` (negative: stop-and-go waves)."""
        return self.ovm.string_stability(self._spacing)

    def _blocks(self):
        a1, a2, a3 = self.ovm.coefficients(self._spacing)
        return blocks(a1, a2, a3, self.ovm.alpha, self.guidance)

    @abc.abstractmethod
    def plant(self, reduced: bool = False) -> control.StateSpace:
        """Linearised plant ``x' = A x + B u`` in full coordinates (or reduced, where defined).

        Parameters
        ----------
        reduced : bool, optional
            The reduced coordinates (the ring's invariant removed).

        Returns
        -------
        control.StateSpace
        """

    def analysis_plant(self) -> control.StateSpace:
        """The plant in the coordinates the analyses use.

        Returns
        -------
        control.StateSpace
        """
        return self.plant()

    def analysis_gain(self, K: ArrayLike) -> NDArray[np.float64]:
        """A full-coordinate gain expressed in the analysis coordinates.

        Parameters
        ----------
        K : array_like, shape (1, 2n)

        Returns
        -------
        ndarray
        """
        return self.check_gain(K)

    def full_gain(self, K_analysis: ArrayLike) -> NDArray[np.float64]:
        """A gain of the analysis coordinates in full coordinates (the inverse of :meth:`analysis_gain`).

        Parameters
        ----------
        K_analysis : array_like, shape (1, nstates of the analysis plant)

        Returns
        -------
        ndarray, shape (1, 2n)
        """
        return self.check_gain(K_analysis)

    def check_gain(self, K: ArrayLike) -> NDArray[np.float64]:
        """A validated full-coordinate gain.

        Parameters
        ----------
        K : array_like, shape (1, 2n)

        Returns
        -------
        ndarray, shape (1, 2n)
        """
        return as_matrix(K, "K", rows=1, cols=2 * self.n, context=f"(1, 2n) = (1, {2 * self.n}) for n={self.n}")

    def sampled_data(self, K: ArrayLike) -> sd.SampledDataSystem:
        """The held loop ``u = -K x(t_k)``.

        Parameters
        ----------
        K : array_like, shape (1, 2n)
            Full-coordinate gain.

        Returns
        -------
        sampledata.SampledDataSystem
            In the analysis coordinates.
        """
        return sd.SampledDataSystem(self.analysis_plant(), self.analysis_gain(K))

    def _weights(self, gamma_s, gamma_v, gamma_u, convention):
        if convention not in H2_CONVENTIONS:
            raise InvalidValueError(f"convention must be one of {H2_CONVENTIONS}; got {convention!r}")
        g = np.tile([as_positive(gamma_s, "gamma_s"), as_positive(gamma_v, "gamma_v")], self.n)
        r = as_positive(gamma_u, "gamma_u")
        return (np.diag(g), r) if convention == "code" else (np.diag(g**2), r**2)

    def cost_weights(
        self, gamma_s: float = 0.03, gamma_v: float = 0.15, gamma_u: float = 1.0, *, convention: str = "code"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The paper's H2 weights as an LQ cost in the analysis coordinates.

        Parameters
        ----------
        gamma_s, gamma_v, gamma_u : float
            Weights on spacing, velocity and control (Table I).
        convention : {"code", "text"}
            As in :meth:`h2_controller`.

        Returns
        -------
        Q : ndarray, shape (nstates, nstates)
            State weight in the coordinates of :meth:`analysis_plant`.
        R : ndarray, shape (1, 1)
        """
        Q, r = self._weights(gamma_s, gamma_v, gamma_u, convention)
        return self._analysis_weight(Q), np.array([[r]])

    def _analysis_weight(self, Q: NDArray[np.float64]) -> NDArray[np.float64]:
        return Q

    def h2_controller(
        self,
        gamma_s: float = 0.03,
        gamma_v: float = 0.15,
        gamma_u: float = 1.0,
        k_mult: float = 1.0,
        *,
        convention: str = "code",
        method: str = "riccati",
    ) -> NDArray[np.float64]:
        """The paper's H2-optimal gain ``K`` (1 x 2n, full coordinates), times `k_mult`.

        Parameters
        ----------
        gamma_s, gamma_v, gamma_u : float
            Weights on spacing, velocity and control (Table I).
        k_mult : float
            Scale of the gain (Table I's ``k_mult``), > 0.
        convention : {"code", "text"}
            How the gammas become ``Q`` and ``R``; see :data:`H2_CONVENTIONS`.
        method : {"riccati", "sdp"}
            Passed to :func:`sampledata.h2_state_feedback`.

        Returns
        -------
        ndarray, shape (1, 2n)
        """
        k_mult = as_positive(k_mult, "k_mult")
        Q, R = self._weights(gamma_s, gamma_v, gamma_u, convention)
        K = self._h2(Q, R, method)
        return k_mult * K

    def _h2(self, Q, R, method):
        return sd.h2_state_feedback(self.plant(), Q, [[R]], method=method)
