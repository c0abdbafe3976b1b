"""A continuous plant under a digital (dynamic) controller whose output is held between samples.

The controller ``xc_{k+1} = Ac xc_k + Bc e_k``, ``u_k = Cc xc_k + Dc e_k`` runs at
the sampling instants on the error ``e_k = -y_k`` (negative feedback, as
``control.feedback``), with ``y = C x + D u``; its output is held until the
next sample, whose time may vary while ``Ac, Bc, Cc, Dc`` stay fixed, as in a
real implementation. With ``M = I + Dc D`` (invertible: the loop is well
posed) the sampled input is ``u_k = Lx x_k + Lc xc_k``, ``Lx = -M^-1 Dc C``,
``Lc = M^-1 Cc``, and the samples of ``z = (x, xc)`` obey one linear map per hold::

    Phi(h) = [[e^{Ah} + Gamma(h) B Lx, Gamma(h) B Lc],
              [-Bc (C + D Lx),         Ac - Bc D Lc ]],   Gamma(h) = int_0^h e^{As} ds.

So the exact periodic analysis of :mod:`sampledata.exact` applies unchanged.
As ``h -> 0`` the plant freezes while the controller keeps stepping, so a
digital loop need not be stable for short holds: its periodic limit is the end
of the stable interval that contains the controller's own period ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import scipy.linalg

import control
import numpy as np
from numpy.typing import NDArray

from .errors import DimensionError, InvalidValueError, TimeDomainError
from .loop import HeldLoop, delayed_map
from .system import continuous_plant
from .validation import as_matrix

__all__ = ["DigitalLoop", "require_static"]


def _discrete_controller(controller) -> control.StateSpace:
    if isinstance(controller, control.TransferFunction):
        controller = control.ss(controller)
    if not isinstance(controller, control.StateSpace):
        raise InvalidValueError(f"controller must be a control.StateSpace or control.TransferFunction; "
                                f"got {type(controller).__name__}")
    if not control.isdtime(controller, strict=True):
        raise TimeDomainError("controller must be discrete-time (dt > 0 or True, e.g. from control.sample_system); "
                              f"got dt={controller.dt}")
    return controller


@dataclass(frozen=True, init=False, eq=False)
class DigitalLoop(HeldLoop):
    """A continuous plant in negative feedback with a discrete-time controller, its output held.

    Parameters
    ----------
    plant : control.StateSpace or control.TransferFunction
        Continuous-time plant ``x' = A x + B u``, ``y = C x + D u``.
    controller : control.StateSpace or control.TransferFunction
        Discrete-time controller from ``y``'s error ``e = -y`` to ``u`` (for
        example ``control.sample_system`` of a PI controller). A transfer
        function is realised by ``control.ss``.

    Attributes
    ----------
    A, B, C, D : ndarray
        The plant.
    Ac, Bc, Cc, Dc : ndarray
        The controller.
    dt : float
        The controller's own sampling period (``nan`` when its ``dt`` is True).
    input_gains : tuple of ndarray
        ``(Lx, Lc)``: the sampled input is ``u_k = Lx x_k + Lc xc_k``.

    Raises
    ------
    TimeDomainError
        If the plant is not continuous-time or the controller not discrete-time.
    DimensionError
        If the controller's inputs and outputs do not match the plant's outputs and inputs.
    InvalidValueError
        If the loop is ill posed (``I + Dc D`` singular).
    """

    is_digital: ClassVar[bool] = True
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    Ac: NDArray[np.float64]
    Bc: NDArray[np.float64]
    Cc: NDArray[np.float64]
    Dc: NDArray[np.float64]
    dt: float
    input_gains: tuple[NDArray[np.float64], NDArray[np.float64]]

    def __init__(self, plant, controller) -> None:
        plant, controller = continuous_plant(plant), _discrete_controller(controller)
        A = as_matrix(plant.A, "plant.A", square=True)
        n = A.shape[0]
        B = as_matrix(plant.B, "plant.B", rows=n)
        C = as_matrix(plant.C, "plant.C", cols=n)
        D = as_matrix(plant.D, "plant.D", rows=C.shape[0], cols=B.shape[1])
        nc = controller.nstates
        if n + nc == 0:
            raise DimensionError("the loop has no states (neither the plant nor the controller has any): a static "
                                 "loop has no dynamics to analyse")
        ctx = f"for a plant with {B.shape[1]} inputs and {C.shape[0]} outputs"
        Ac = as_matrix(controller.A, "controller.A", rows=nc, cols=nc) if nc else np.zeros((0, 0))
        Bc = as_matrix(controller.B, "controller.B", rows=nc, cols=C.shape[0], context=ctx) if nc \
            else np.zeros((0, C.shape[0]))
        Cc = as_matrix(controller.C, "controller.C", rows=B.shape[1], cols=nc, context=ctx) if nc \
            else np.zeros((B.shape[1], 0))
        Dc = as_matrix(controller.D, "controller.D", rows=B.shape[1], cols=C.shape[0], context=ctx)
        M = np.eye(B.shape[1]) + Dc @ D
        cond = np.linalg.cond(M)
        if cond > 1e12:
            raise InvalidValueError(f"the loop is ill posed: I + Dc D is singular (condition {cond:.3g})")
        dt = float("nan") if controller.dt is True else float(controller.dt)
        for name, value in zip(("A", "B", "C", "D", "Ac", "Bc", "Cc", "Dc", "dt"), (A, B, C, D, Ac, Bc, Cc, Dc, dt)):
            if isinstance(value, np.ndarray):
                value = np.array(value)
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        Lx = -np.linalg.solve(M, Dc @ C)
        Lc = np.linalg.solve(M, Cc)
        Lx.setflags(write=False)
        Lc.setflags(write=False)
        object.__setattr__(self, "input_gains", (Lx, Lc))

    @property
    def nstates(self) -> int:
        """States of the sampled loop: the plant's and the controller's."""
        return self.A.shape[0] + self.Ac.shape[0]

    def phi_from_exp(self, E: NDArray[np.float64]) -> NDArray[np.float64]:
        """The lifted map from the plant's augmented exponential.

        Parameters
        ----------
        E : ndarray, shape (2 n, 2 n)
            ``expm(augmented() * h)``.

        Returns
        -------
        ndarray, shape (nstates, nstates)
            ``Phi(h)`` of the module notes.
        """
        n = self.A.shape[0]
        return self.closed_map(E[:n, :n], E[:n, n:] @ self.B)

    def held_input(self, purpose: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The plant's input matrix and the map from the sampled state to the held input.

        Parameters
        ----------
        purpose : str
            What needs them (unused: a digital loop always has them).

        Returns
        -------
        B : ndarray, shape (n, ninputs)
        L : ndarray, shape (ninputs, nstates)
            ``u_k = L (x_k, xc_k)``, that is ``[Lx, Lc]``.
        """
        return self.B, np.hstack(self.input_gains)

    def closed_map(self, Phi: NDArray[np.float64], Gamma: NDArray[np.float64]) -> NDArray[np.float64]:
        """The sampled loop's map from the plant's discretisation over one hold.

        Parameters
        ----------
        Phi, Gamma : ndarray
            ``e^{Ah}`` and ``(int_0^h e^{As} ds) B`` of the plant.

        Returns
        -------
        ndarray, shape (nstates, nstates)
            The map of ``(x_k, xc_k)``, as :meth:`phi_from_exp`.
        """
        Lx, Lc = self.input_gains
        return np.block([[Phi + Gamma @ Lx, Gamma @ Lc], list(self._controller_rows())])

    def _controller_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The controller's update from the sampled state: ``xc_{k+1} = Fx x_k + Fc xc_k``."""
        Lx, Lc = self.input_gains
        return -self.Bc @ (self.C + self.D @ Lx), self.Ac - self.Bc @ self.D @ Lc

    def balanced(self) -> tuple["DigitalLoop", NDArray[np.float64]]:
        """The loop in diagonally balanced coordinates: ``(x, xc) = d * (x_b, xc_b)``.

        ``d`` holds powers of two (``scipy.linalg.matrix_balance`` of the
        loop's coupling pattern), so the scaled matrices are exact and the
        loop is exactly similar to this one: what is certified for it holds
        here with ``P = P_b / (d d^T)``. The inputs and outputs keep their units.

        Returns
        -------
        loop : DigitalLoop
        d : ndarray, shape (nstates,)
        """
        n = self.A.shape[0]
        Lx, Lc = self.input_gains
        u = self.time_unit()  # the plant's rates per time unit: the balance does not depend on the unit
        Fx, Fc = self._controller_rows()
        G = np.block([[np.abs(self.A * u) + np.abs(self.B @ Lx * u), np.abs(self.B @ Lc * u)],
                      [np.abs(Fx), np.abs(Fc)]])
        _, (d, _) = scipy.linalg.matrix_balance(G, permute=False, separate=True)
        d = np.asarray(d, dtype=float)
        dx, dc = d[:n], d[n:]
        out = DigitalLoop.__new__(DigitalLoop)
        parts = {"A": self.A / dx[:, None] * dx[None, :], "B": self.B / dx[:, None], "C": self.C * dx[None, :],
                 "D": self.D, "Ac": self.Ac / dc[:, None] * dc[None, :], "Bc": self.Bc / dc[:, None],
                 "Cc": self.Cc * dc[None, :], "Dc": self.Dc, "dt": self.dt,
                 "input_gains": (Lx * dx[None, :], Lc * dc[None, :])}
        for name, value in parts.items():
            object.__setattr__(out, name, value)
        return out, d

    def delayed_lifted_matrix(self, h: float, reaction_delay: float) -> NDArray[np.float64]:
        """The lifted map of a periodic hold whose controller outputs act `reaction_delay` late.

        The output ``u_k`` computed at ``t_k`` acts on ``[t_k + sigma, t_{k+1} + sigma)``;
        the sampled state is ``(x, xc)`` and the pending outputs, as for static
        feedback (:meth:`SampledDataSystem.delayed_lifted_matrix`). Needs a
        strictly proper plant (``D = 0``): with feedthrough the sampled output
        would depend on the input acting at the sample.

        Parameters
        ----------
        h : float
            Hold length, > 0.
        reaction_delay : float
            Constant delay ``sigma >= 0``.

        Returns
        -------
        ndarray

        Raises
        ------
        InvalidValueError
            For a plant with feedthrough.
        """
        if np.any(self.D):
            raise InvalidValueError("a reaction delay needs a strictly proper plant (D = 0) in a DigitalLoop")
        Lx, Lc = self.input_gains
        n, nc = self.A.shape[0], self.Ac.shape[0]
        lower = np.hstack([-self.Bc @ self.C, self.Ac])

        def free(E):
            return np.vstack([np.hstack([E, np.zeros((n, nc))]), lower])

        return delayed_map(self.A, self.B, free, np.hstack([Lx, Lc]), h, reaction_delay)

    def time_unit(self) -> float:
        """The loop's time scale: the larger of the controller's period and the plant's.

        Returns
        -------
        float
            ``max(dt, 1 / ||A||)`` in seconds (``dt`` alone for a static plant).
        """
        rate = float(np.linalg.norm(self.A, 2))
        plant = 1.0 / rate if rate > 0 else 0.0
        dt = 0.0 if np.isnan(self.dt) else self.dt
        return max(dt, plant) or 1.0

    def shortest_hold(self) -> float | None:
        """The controller's own period, where its analyses start (None when its ``dt`` is True).

        Returns
        -------
        float or None
        """
        return None if np.isnan(self.dt) else self.dt

    def __repr__(self) -> str:
        return (f"DigitalLoop(plant states={self.A.shape[0]}, controller states={self.Ac.shape[0]}, "
                f"dt={self.dt:g})")


def require_static(sys, purpose: str) -> None:
    """Refuse a :class:`DigitalLoop` where an analysis needs static feedback.

    Parameters
    ----------
    sys : SampledDataSystem or DigitalLoop
    purpose : str
        The analysis, for the message.

    Raises
    ------
    InvalidValueError
        For a :class:`DigitalLoop`, saying why and what applies instead.
    """
    if sys.is_digital:
        raise static_only(purpose)


def static_only(purpose: str) -> InvalidValueError:
    """The error of an analysis that needs a continuous loop ``A + A1`` on a loop without one.

    Parameters
    ----------
    purpose : str
        The analysis, for the message.

    Returns
    -------
    InvalidValueError
    """
    return InvalidValueError(
        f"{purpose} needs static feedback (a SampledDataSystem): a DigitalLoop's controller has its own "
        "state, so there is no continuous loop A + A1 and Prop. 1-5's functionals do not apply; its exact "
        "periodic analysis (spectral_radius, stability_map, periodic_hold_limit) and lifted_hold_limit do")

