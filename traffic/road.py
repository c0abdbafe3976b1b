"""What every road shares: equilibrium checks, the H2 controller, sampled-data systems."""

from __future__ import annotations

import abc
from typing import ClassVar, Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

import sampledata as sd
from sampledata.validation import as_matrix, as_positive
from sampledata.errors import DimensionError, InvalidValueError

from ._blocks import GUIDANCE, blocks
from .car_following import CarFollowingModel
from .drivers import as_drivers, common_equilibrium
from .ovm import OVM

__all__ = ["Road", "H2_CONVENTIONS"]

#: "code": Q = diag(gamma_s, gamma_v, ...), R = gamma_u, as in the code the
#: paper adopted (Zheng et al. 2020); it reproduces the paper's numbers (the
#: default ring's hold limit of about 1.66 s). "text": Q^(1/2) = diag(gamma),
#: R^(1/2) = gamma_u, as the paper's Eq. H2_param writes (about 3.1 s).
H2_CONVENTIONS = ("code", "text")


class Road(abc.ABC):
    """Base of :class:`RingRoad` and :class:`OpenRoad`: n car-following vehicles, some of them guided.

    Parameters
    ----------
    n : int
        Vehicles, >= 2.
    spacing : float
        Mean equilibrium spacing (m). With one driver model it is every
        vehicle's spacing s* and must lie inside the model's spacing range
        (the OVM's ``(s_st, s_go)``); with a driver per vehicle the spacings
        are those of the common equilibrium
        (:func:`traffic.drivers.common_equilibrium`).
    model : car-following model or sequence of them
        The drivers' model (:class:`~traffic.OVM`, :class:`~traffic.IDM`,
        :class:`~traffic.FVDM`), or one per vehicle, of one kind or several
        (:func:`traffic.drivers.drivers`).
    guidance : {"acceleration", "velocity"}
        What the held instructions set: the acceleration (any model), or the
        desired velocity (models with a relaxation to one: the OVM, the FVDM).
    guided : int or sequence of int
        The guided vehicles (1..n, distinct), one input each, in increasing
        order of position.
    action_step : float, optional
        The human drivers' decision interval (s): each holds its acceleration
        for `action_step` seconds between decisions, every driver deciding at
        ``k action_step`` (SUMO's ``actionStepLength``, its drivers inserted
        together). None: they react continuously (the paper's model).

    Attributes
    ----------
    closed : bool
        True for a closed road (the ring: vehicle 1 follows vehicle n), False
        for an open one (vehicle 1 follows a head vehicle).
    length : float
        Road the vehicles occupy at equilibrium (m): the ring's circumference,
        the platoon's extent behind the head on the open road.
    """

    closed: ClassVar[bool]
    length: float

    def __init__(self, n: int, spacing: float, model: CarFollowingModel | Sequence[CarFollowingModel],
                 guidance: str, guided: int | Sequence[int] = 1, action_step: float | None = None) -> None:
        self.action_step = None if action_step is None else as_positive(action_step, "action_step")
        if not isinstance(n, (int, np.integer)) or n < 2:
            raise InvalidValueError(f"n must be an integer >= 2; got {n!r}")
        population = as_drivers(model, int(n))
        if guidance not in GUIDANCE:
            raise InvalidValueError(f"guidance must be one of {GUIDANCE}; got {guidance!r}")
        spacing = as_positive(spacing, "spacing")
        self.n, self.guidance, self.drivers = int(n), guidance, population
        self.guided = _guided(guided, self.n)
        if guidance == "velocity":
            for g in self.guided:
                if population[g - 1].relaxation is None:
                    raise InvalidValueError(f"guidance='velocity' sets a desired velocity, which "
                                            f"{type(population[g - 1]).__name__} (vehicle {g}) does not have; "
                                            "use guidance='acceleration'")
        self.model = population[0] if self.homogeneous else population
        if self.homogeneous:
            first = population[0]
            first.check_spacing(spacing)
            self.spacings, self._velocity = np.full(self.n, spacing), float(first.equilibrium_velocity(spacing))
        else:
            self.spacings, self._velocity = common_equilibrium(population, self.n * spacing)
        self.spacings.setflags(write=False)
        self._spacing = spacing

    @abc.abstractmethod
    def replace(self, *, guided: int | Sequence[int] | None = None,
                model: CarFollowingModel | Sequence[CarFollowingModel] | None = None,
                ovm: CarFollowingModel | Sequence[CarFollowingModel] | None = None) -> "Road":
        """The same road with other guided vehicles or drivers.

        Parameters
        ----------
        guided : int or sequence of int, optional
        model : car-following model or sequence of them, optional
        ovm : optional
            The old name of `model`.

        Returns
        -------
        Road
            Of the same kind, the rest unchanged.
        """

    def with_action_step(self, action_step: float | None) -> "Road":
        """The same road, its human drivers deciding every `action_step` seconds (None: continuously).

        Parameters
        ----------
        action_step : float or None

        Returns
        -------
        Road
        """
        out = self.replace()
        out.action_step = None if action_step is None else as_positive(action_step, "action_step")
        return out

    def _action_repr(self) -> str:
        return "" if self.action_step is None else f", action_step={self.action_step:g}"

    @property
    def ovm(self) -> CarFollowingModel | tuple[CarFollowingModel, ...]:
        """The old name of :attr:`model`: the one driver model, or the drivers."""
        return self.model

    def rotation(self) -> NDArray[np.float64] | None:
        """A symmetry of the staggered loop from one guided vehicle to the next (:meth:`RingRoad.rotation`).

        Returns
        -------
        ndarray or None
            None here: a road has none unless it says so.
        """
        return None

    @property
    def homogeneous(self) -> bool:
        """Whether every driver has the same model and parameters."""
        return all(d == self.drivers[0] for d in self.drivers)

    def _drivers_repr(self) -> str:
        """The drivers for a repr: the one model, or per kind its count and parameter ranges."""
        if self.homogeneous:
            return repr(self.drivers[0])
        kinds = []
        for kind in dict.fromkeys(type(d) for d in self.drivers):
            some = [d for d in self.drivers if type(d) is kind]
            ranges = ", ".join(f"{name} {min(getattr(d, name) for d in some):.4g}.."
                               f"{max(getattr(d, name) for d in some):.4g}" for name in kind.PARAMETERS)
            kinds.append(f"{len(some)} {kind.__name__} ({ranges})")
        return f"<{self.n} drivers who differ: {'; '.join(kinds)}; road.drivers has each>"

    @property
    def ninputs(self) -> int:
        """Guided vehicles: the plant's inputs."""
        return len(self.guided)

    @property
    def equilibrium(self) -> tuple[float, float]:
        """``(s*, v*)``: mean equilibrium spacing (m) and the common velocity (m/s); per vehicle: :attr:`spacings`."""
        return self._spacing, self._velocity

    @property
    def string_stability(self) -> float:
        """The worst driver's string-stability criterion (negative: stop-and-go waves).

        OVM drivers: the paper's ``alpha + 2 beta - 2 V'(s*)`` (1/s); any
        other model, or a mix: ``a2^2 - a3^2 - 2 a1`` (1/s^2,
        :meth:`traffic.car_following.CarFollowingModel.string_stability`).
        """
        if self._paper_criterion:
            return min(d.string_stability(s) for d, s in zip(self.drivers, self.spacings))
        return min(CarFollowingModel.string_stability(d, s) for d, s in zip(self.drivers, self.spacings))

    @property
    def _paper_criterion(self) -> bool:
        return all(isinstance(d, OVM) for d in self.drivers)

    @property
    def string_criterion(self) -> str:
        """:attr:`string_stability`'s unit and formula, for a printed line."""
        return "1/s (alpha + 2 beta - 2 V'(s))" if self._paper_criterion else "1/s^2 (a2^2 - a3^2 - 2 a1)"

    def _chain(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``A`` and ``B`` of the vehicles in a line, and vehicle 1's block on its leader's state."""
        N = 2 * self.n
        A, B = np.zeros((N, N)), np.zeros((N, self.ninputs))
        lead = np.zeros((2, 2))
        for i, (driver, s) in enumerate(zip(self.drivers, self.spacings)):
            guided = i + 1 in self.guided
            D1, D2, C1, C2, B1 = blocks(*driver.coefficients(float(s)), (driver.relaxation or 0.0) if guided else 0.0,
                                        self.guidance)
            diag, sub = (C1, C2) if guided else (D1, D2)
            A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = diag
            if i > 0:
                A[2 * i:2 * i + 2, 2 * i - 2:2 * i] = sub
            else:
                lead = sub
            if guided:
                B[2 * i:2 * i + 2, self.guided.index(i + 1)] = B1[:, 0]
        return A, B, lead

    def _inputs(self) -> list[str]:
        return ["u"] if self.ninputs == 1 else [f"u{g}" for g in self.guided]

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

    @property
    def T(self) -> NDArray[np.float64]:
        """``x = T z``: analysis to full coordinates (the identity where nothing is reduced)."""
        return np.eye(2 * self.n)

    @property
    def S(self) -> NDArray[np.float64]:
        """``z = S x``: full to analysis coordinates (the identity where nothing is reduced)."""
        return np.eye(2 * self.n)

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
        K : array_like, shape (ninputs, 2n)

        Returns
        -------
        ndarray
        """
        return self.check_gain(K)

    def full_gain(self, K_analysis: ArrayLike) -> NDArray[np.float64]:
        """A gain of the analysis coordinates in full coordinates (the inverse of :meth:`analysis_gain`).

        Parameters
        ----------
        K_analysis : array_like, shape (ninputs, nstates of the analysis plant)

        Returns
        -------
        ndarray, shape (ninputs, 2n)
        """
        return self.check_gain(K_analysis)

    def check_gain(self, K: ArrayLike) -> NDArray[np.float64]:
        """A validated full-coordinate gain.

        Parameters
        ----------
        K : array_like, shape (ninputs, 2n)

        Returns
        -------
        ndarray, shape (ninputs, 2n)
        """
        m = self.ninputs
        return as_matrix(K, "K", rows=m, cols=2 * self.n,
                         context=f"(ninputs, 2n) = ({m}, {2 * self.n}) for n={self.n} and guided={list(self.guided)}")

    def sampled_data(self, K: ArrayLike) -> sd.SampledDataSystem:
        """The held loop ``u = -K x(t_k)``.

        Parameters
        ----------
        K : array_like, shape (ninputs, 2n)
            Full-coordinate gain.

        Returns
        -------
        sampledata.SampledDataSystem
            In the analysis coordinates.

        Raises
        ------
        InvalidValueError
            When the drivers decide every :attr:`action_step` seconds: this
            loop of drivers who react continuously does not describe them
            (:meth:`multirate_loop` does).
        """
        if self.action_step is not None:
            raise InvalidValueError(
                f"the drivers decide every action_step={self.action_step:g} s, and the held loop of drivers who react "
                "continuously does not describe them: use road.multirate_loop(K, hold) (exact periodic analysis), or "
                "road.with_action_step(None) for the continuous drivers")
        return sd.SampledDataSystem(self.analysis_plant(), self.analysis_gain(K))

    def multirate_loop(self, K: ArrayLike, hold: float, *, step: float = 0.01) -> sd.MultirateLoop:
        """The linearised loop of drivers who decide every :attr:`action_step` s beside instructions held `hold` s.

        Each human driver's acceleration is an input held between its
        decisions, its linearised car-following law the gain (group 0, every
        driver deciding at ``k action_step``); the guided vehicles'
        instructions ``u = -K x`` are group 1, refreshed together every
        `hold` seconds from ``t = 0``. Velocity guidance keeps the guided
        driver's own relaxation continuous (only its instruction is held).

        Parameters
        ----------
        K : array_like, shape (ninputs, 2n)
            Full-coordinate gain.
        hold : float
            The instruction's period (s), a multiple of `step`.
        step : float, optional
            The grid of the action step and the hold (s).

        Returns
        -------
        sampledata.MultirateLoop
            In the analysis coordinates; its spectral radius is below 1
            exactly when the periodic loop is stable.
        """
        if self.action_step is None:
            raise InvalidValueError("the drivers react continuously (action_step is None): use road.sampled_data(K), "
                                    "or road.with_action_step(T)")
        T, S = self.T, self.S
        A_full = self._full_matrices()
        humans = [2 * i + 1 for i in range(self.n) if i + 1 not in self.guided]
        A0 = A_full.copy()
        A0[humans] = 0.0
        rows = np.eye(2 * self.n)[:, humans]
        Bh, Kh = S @ rows, -A_full[humans] @ T
        plant = self.analysis_plant()
        A = S @ A0 @ T
        Bg = np.asarray(plant.B, dtype=float)
        B = np.hstack([Bh, Bg])
        gain = np.vstack([Kh, self.analysis_gain(K)])
        N = A.shape[0]
        system = sd.SampledDataSystem(control.ss(A, B, np.eye(N), np.zeros((N, B.shape[1]))), gain)
        groups = [list(range(len(humans))), list(range(len(humans), B.shape[1]))]
        return sd.MultirateLoop(system, [self.action_step, hold], groups, step=step)

    def _full_matrices(self) -> NDArray[np.float64]:
        """``A`` of the plant in full coordinates (the ring closed, the open road's head left out)."""
        return np.asarray(self.plant().A, dtype=float)

    def _weights(self, gamma_s, gamma_v, gamma_u, convention):
        if convention not in H2_CONVENTIONS:
            raise InvalidValueError(f"convention must be one of {H2_CONVENTIONS}; got {convention!r}")
        g = np.tile([as_positive(gamma_s, "gamma_s"), as_positive(gamma_v, "gamma_v")], self.n)
        r = np.asarray(gamma_u, dtype=float) if np.ndim(gamma_u) else np.full(self.ninputs, gamma_u, dtype=float)
        if r.shape != (self.ninputs,):
            raise DimensionError(f"gamma_u has shape {r.shape}; expected a number or one per guided vehicle, "
                                 f"shape ({self.ninputs},)")
        r = np.array([as_positive(x, "gamma_u") for x in r])
        return (np.diag(g), np.diag(r)) if convention == "code" else (np.diag(g**2), np.diag(r**2))

    def cost_weights(
        self, gamma_s: float = 0.03, gamma_v: float = 0.15, gamma_u: float = 1.0, *, convention: str = "code"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The paper's H2 weights as an LQ cost in the analysis coordinates.

        Parameters
        ----------
        gamma_s, gamma_v : float
            Weights on spacing and velocity (Table I).
        gamma_u : float or array_like, shape (ninputs,)
            Weight on control, one per guided vehicle or the same for all.
        convention : {"code", "text"}
            As in :meth:`h2_controller`.

        Returns
        -------
        Q : ndarray, shape (nstates, nstates)
            State weight in the coordinates of :meth:`analysis_plant`.
        R : ndarray, shape (ninputs, ninputs)
        """
        Q, R = self._weights(gamma_s, gamma_v, gamma_u, convention)
        return self._analysis_weight(Q), R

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
        """The paper's H2-optimal gain ``K`` (ninputs x 2n, full coordinates), times `k_mult`.

        Parameters
        ----------
        gamma_s, gamma_v : float
            Weights on spacing and velocity (Table I).
        gamma_u : float or array_like, shape (ninputs,)
            Weight on each guided vehicle's control (Table I's, the same for all by default).
        k_mult : float
            Scale of the gain (Table I's ``k_mult``), > 0.
        convention : {"code", "text"}
            How the gammas become ``Q`` and ``R``; see :data:`H2_CONVENTIONS`.
        method : {"riccati", "sdp"}
            Passed to :func:`sampledata.h2_state_feedback`.

        Returns
        -------
        ndarray, shape (ninputs, 2n)
        """
        k_mult = as_positive(k_mult, "k_mult")
        Q, R = self._weights(gamma_s, gamma_v, gamma_u, convention)
        K = self._h2(Q, R, method)
        return k_mult * K

    def _h2(self, Q, R, method):
        return sd.h2_state_feedback(self.plant(), Q, R, method=method)


def _guided(guided: int | Sequence[int], n: int) -> tuple[int, ...]:
    """The guided positions, validated and sorted."""
    items = [guided] if isinstance(guided, (int, np.integer)) and not isinstance(guided, bool) else guided
    try:
        positions = list(items)  # type: ignore[arg-type]
    except TypeError:
        positions = [None]  # type: ignore[list-item]
    if not positions or not all(isinstance(g, (int, np.integer)) and not isinstance(g, bool) and 1 <= g <= n
                                for g in positions):
        raise InvalidValueError(f"guided must be an integer in [1, n={n}] or a non-empty sequence of them; "
                                f"got {guided!r}")
    if len(set(positions)) != len(positions):
        raise InvalidValueError(f"guided lists a vehicle twice: {guided!r}")
    return tuple(sorted(int(g) for g in positions))
