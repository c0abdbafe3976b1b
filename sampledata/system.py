"""The zero-order-hold sampled-data system x' = A x + A1 x(t_k)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._balance import balancing
from .errors import DimensionError, InvalidValueError, MissingDataError, TimeDomainError
from .loop import MAX_PENDING, HeldLoop, delayed_map, hold_exponential
from .validation import as_matrix, as_positive

__all__ = ["SampledDataSystem", "MAX_PENDING"]


def _states(A: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Refuse a loop without states: a held static gain has no dynamics to analyse."""
    if A.shape[0] == 0:
        raise DimensionError(f"{name} has no states (A has shape {A.shape}); a sampled-data loop needs at least one")
    return A


def _input_columns(plant: control.StateSpace, inputs) -> list[int]:
    """Column indices of the named (or indexed) plant inputs; all by default."""
    m = plant.ninputs
    if inputs is None:
        return list(range(m))
    if isinstance(inputs, (str, int)):
        inputs = [inputs]
    names = list(getattr(plant, "input_labels", []) or [])
    cols = []
    for item in inputs:
        if isinstance(item, str):
            if item not in names:
                raise InvalidValueError(f"inputs names {item!r}, which is not one of the plant's inputs {names}")
            cols.append(names.index(item))
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool) and 0 <= item < m:
            cols.append(int(item))
        else:
            raise InvalidValueError(f"inputs must hold input names or indices in [0, {m}); got {item!r}")
    if not cols or len(set(cols)) != len(cols):
        raise InvalidValueError(f"inputs must name distinct plant inputs; got {list(inputs)!r}")
    return cols


def continuous_plant(plant) -> control.StateSpace:
    """A continuous-time state-space plant, or a clear error."""
    if isinstance(plant, control.TransferFunction):
        plant = control.ss(plant)
    if not isinstance(plant, control.StateSpace):
        raise InvalidValueError(
            f"plant must be a control.StateSpace or control.TransferFunction; got {type(plant).__name__} "
            "(use SampledDataSystem.from_matrices for bare matrices)"
        )
    if not control.isctime(plant):
        raise TimeDomainError(f"plant must be continuous-time (dt=0); got dt={plant.dt}")
    return plant


@dataclass(frozen=True, init=False, eq=False)
class SampledDataSystem(HeldLoop):
    """A continuous plant under state feedback held constant between updates.

    The feedback ``u(t) = -K x(t_k)`` for ``t in [t_k, t_{k+1})`` gives
    ``x'(t) = A x(t) + A1 x(t_k)`` with ``A1 = -B K``.

    Parameters
    ----------
    plant : control.StateSpace or control.TransferFunction
        Continuous-time plant ``x' = A x + B u`` (``dt`` 0 or None). Its
        ``C`` and ``D`` are not used: the feedback is on the full state. A
        transfer function is realised by ``control.ss`` (python-control's
        state-space realisation of it), and `K` acts on that realisation's
        states; for feedback on its output use :meth:`from_output_feedback`.
    K : array_like, shape (ninputs, nstates)
        State-feedback gain of ``u = -K x(t_k)``.
    inputs : sequence of str or int, optional
        The plant inputs the feedback drives, by python-control signal name
        or index (all by default). The others are disturbance inputs ``w``:
        their columns are ``Bw``, the default ``Bd`` of the H-infinity
        analyses (Prop. 4).

    Attributes
    ----------
    A, A1 : ndarray, shape (nstates, nstates)
    B : ndarray, shape (nstates, ninputs), or None when built from matrices
    K : ndarray, shape (ninputs, nstates), or None when built from matrices
    Bw : ndarray, shape (nstates, ndisturbances), or None
        The plant's other inputs (None when there are none).
    state_labels : tuple of str
        The plant's state names (``x[i]`` when built from matrices).
    plant : control.StateSpace or None
        The state-space plant the gain acts on: for a transfer function, the
        realisation ``control.ss`` gave it (its states in this order); None
        when built from matrices.

    See Also
    --------
    from_matrices : build from ``A`` and ``A1`` alone.

    Examples
    --------
    >>> import control
    >>> plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], [[1, 0]], 0)
    >>> sys = SampledDataSystem(plant, [[3.75, 11.5]])
    >>> sys.nstates, sys.ninputs
    (2, 1)
    """

    A: NDArray[np.float64]
    A1: NDArray[np.float64]
    B: NDArray[np.float64] | None
    K: NDArray[np.float64] | None
    state_labels: tuple[str, ...]
    Bw: NDArray[np.float64] | None
    plant: control.StateSpace | None

    def __init__(self, plant: control.StateSpace | control.TransferFunction, K: ArrayLike, *,
                 inputs: Sequence[str | int] | None = None) -> None:
        plant = continuous_plant(plant)
        A = _states(as_matrix(plant.A, "plant.A", square=True), "plant")
        n = A.shape[0]
        B_all = as_matrix(plant.B, "plant.B", rows=n, context=f"to match plant.A {A.shape}")
        used = _input_columns(plant, inputs)
        B = np.array(B_all[:, used])
        rest = [j for j in range(B_all.shape[1]) if j not in used]
        Kmat = as_matrix(K, "K", rows=B.shape[1], cols=n, context=f"(ninputs, nstates) for the {len(used)} "
                         f"controlled inputs of plant.B {B_all.shape}")
        A1 = -B @ Kmat
        for M in (A1, B):
            M.setflags(write=False)
        Bw = None
        if rest:
            Bw = np.array(B_all[:, rest])
            Bw.setflags(write=False)
        labels = tuple(getattr(plant, "state_labels", None) or (f"x[{i}]" for i in range(n)))
        self._set(A, A1, B, Kmat, labels, Bw, plant)

    def _set(self, A, A1, B, K, labels, Bw=None, plant=None) -> None:
        object.__setattr__(self, "plant", plant)
        object.__setattr__(self, "Bw", Bw)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "A1", A1)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "state_labels", tuple(labels))

    @classmethod
    def from_output_feedback(cls, plant: control.StateSpace | control.TransferFunction,
                             K: ArrayLike, *, inputs: Sequence[str | int] | None = None) -> "SampledDataSystem":
        """The loop under static output feedback ``u(t) = -K y(t_k)`` with ``y = C x + D u``.

        With a feedthrough ``D`` the sampled input solves ``u = -K (C x + D u)``,
        so the loop is the state feedback ``u = -(I + K D)^{-1} K C x(t_k)``;
        that equivalent gain is the system's ``K``, and the analyses (reaction
        delay included) apply unchanged.

        Parameters
        ----------
        plant : control.StateSpace or control.TransferFunction
            Continuous-time plant with outputs ``y = C x + D u``.
        K : array_like, shape (ninputs, noutputs)
            Output-feedback gain.
        inputs : sequence of str or int, optional
            The inputs the feedback drives, as for the constructor.

        Returns
        -------
        SampledDataSystem

        Raises
        ------
        InvalidValueError
            If the loop is ill posed (``I + K D`` singular).
        DimensionError
            If `K` does not have shape (ninputs, noutputs).
        """
        plant = continuous_plant(plant)
        C = as_matrix(plant.C, "plant.C")
        D = as_matrix(plant.D, "plant.D", rows=C.shape[0])[:, _input_columns(plant, inputs)]
        Ky = as_matrix(K, "K", rows=D.shape[1], cols=C.shape[0], context=f"(ninputs, noutputs) for plant.D {D.shape}")
        well = np.eye(D.shape[1]) + Ky @ D
        cond = np.linalg.cond(well)
        if cond > 1e12:
            raise InvalidValueError(f"the loop is ill posed: I + K D is singular (condition {cond:.3g})")
        return cls(plant, np.linalg.solve(well, Ky @ C), inputs=inputs)

    @classmethod
    def from_matrices(cls, A: ArrayLike, A1: ArrayLike) -> "SampledDataSystem":
        """Build ``x' = A x + A1 x(t_k)`` from the two matrices alone.

        Analyses that need ``B`` and ``K`` separately (reaction delay) raise
        :class:`~sampledata.errors.MissingDataError` on such a system.
        """
        Am = _states(as_matrix(A, "A", square=True), "A")
        A1m = as_matrix(A1, "A1", rows=Am.shape[0], cols=Am.shape[0], context=f"to match A {Am.shape}")
        obj = cls.__new__(cls)
        obj._set(Am, A1m, None, None, (f"x[{i}]" for i in range(Am.shape[0])))
        return obj

    @property
    def nstates(self) -> int:
        return self.A.shape[0]

    @property
    def ninputs(self) -> int | None:
        """Number of plant inputs, or None when built from matrices."""
        return None if self.B is None else self.B.shape[1]

    def require_input_data(self, purpose: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The plant's input matrix and the gain, which some analyses need separately.

        Parameters
        ----------
        purpose : str
            What needs them, for the error message.

        Returns
        -------
        B : ndarray, shape (nstates, ninputs)
        K : ndarray, shape (ninputs, nstates)

        Raises
        ------
        MissingDataError
            If the system was built with :meth:`from_matrices`.
        """
        if self.B is None or self.K is None:
            raise MissingDataError(
                f"{purpose} needs B and K separately, but this system was built with "
                "from_matrices(A, A1); build it from a plant and a gain instead"
            )
        return self.B, self.K

    def held_input(self, purpose: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The plant's input matrix and the map from the sampled state to the held input.

        Parameters
        ----------
        purpose : str
            What needs them, for the error message.

        Returns
        -------
        B : ndarray, shape (nstates, ninputs)
        L : ndarray, shape (ninputs, nstates)
            ``u_k = L x_k``, that is ``-K``.

        Raises
        ------
        MissingDataError
            If the system was built with :meth:`from_matrices`.
        """
        B, K = self.require_input_data(purpose)
        return B, -K

    def closed_map(self, Phi: NDArray[np.float64], Gamma: NDArray[np.float64]) -> NDArray[np.float64]:
        """The sampled loop's map from the plant's discretisation over one hold.

        Parameters
        ----------
        Phi, Gamma : ndarray
            ``e^{Ah}`` and ``(int_0^h e^{As} ds) B``.

        Returns
        -------
        ndarray, shape (nstates, nstates)
            ``Phi - Gamma K``.
        """
        _, K = self.require_input_data("the closed map")
        return Phi - Gamma @ K

    @property
    def closed_loop_matrix(self) -> NDArray[np.float64]:
        """``A + A1``, the loop under continuous (unheld) feedback."""
        return self.A + self.A1

    def closed_loop(self) -> control.StateSpace:
        """Continuous closed loop ``x' = (A + A1) x + B r`` with the state as output.

        ``r`` is an additive input at the plant input (no input when built
        from matrices).

        Returns
        -------
        control.StateSpace
        """
        n = self.nstates
        B = np.zeros((n, 0)) if self.B is None else self.B
        return control.ss(self.closed_loop_matrix, B, np.eye(n), np.zeros((n, B.shape[1])),
                          states=list(self.state_labels))

    def time_unit(self) -> float:
        """The loop's own time unit (:func:`sampledata.scaling.time_unit`).

        Returns
        -------
        float
            ``1 / c`` seconds of its normalisation.
        """
        return 1.0 / balancing(self.A, self.A1)[1]

    def continuous_eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of ``A + A1``, the loop under continuous feedback.

        Returns
        -------
        ndarray, shape (nstates,)
        """
        return np.linalg.eigvals(self.closed_loop_matrix).astype(complex)

    def delayed_lifted_matrix(self, h: float, reaction_delay: float) -> NDArray[np.float64]:
        """Lifted map of a periodic hold `h` whose instructions act `reaction_delay` late.

        Instruction ``u_k = -K x(t_k)`` acts on ``[t_k + sigma, t_{k+1} + sigma)``.
        With ``sigma = d h + r`` (``0 <= r < h``) the state ``x_k`` is augmented
        with the ``d + 1`` previous instructions ``u_{k-1}, ..., u_{k-d-1}``::

            x_{k+1} = e^{Ah} x_k + Gamma(h - r) B u_{k-d} + (Gamma(h) - Gamma(h - r)) B u_{k-d-1}

        (``e^{A(h-r)} Gamma(r) = Gamma(h) - Gamma(h - r)``). Needs ``B`` and ``K``.

        Parameters
        ----------
        h : float
            Hold length, > 0.
        reaction_delay : float
            Constant delay ``sigma >= 0``, at most ``MAX_PENDING * h``.

        Returns
        -------
        ndarray, shape (nstates + (d + 1) ninputs, same)

        Raises
        ------
        InvalidValueError
            If ``reaction_delay / h`` exceeds :data:`MAX_PENDING`.
        MissingDataError
            For a system built from matrices.
        """
        B, K = self.require_input_data("a reaction delay")
        return delayed_map(self.A, B, lambda E: E, -K, h, reaction_delay)

    def lifted(self, h: float) -> control.StateSpace:
        """The lifted system ``x_{k+1} = Phi(h) x_k + Gamma(h) B r_k``.

        Parameters
        ----------
        h : float
            Hold length, > 0.

        Returns
        -------
        control.StateSpace
            Discrete time with ``dt = h``; the state as output.
        """
        h = as_positive(h, "h")
        n = self.nstates
        E = hold_exponential(self.augmented(), h)
        Phi = self.phi_from_exp(E)
        B = np.zeros((n, 0)) if self.B is None else E[:n, n:] @ self.B
        return control.ss(Phi, B, np.eye(n), np.zeros((n, B.shape[1])), dt=h,
                          states=list(self.state_labels))

    def phi_from_exp(self, E: NDArray[np.float64]) -> NDArray[np.float64]:
        """The lifted map from the augmented exponential.

        Parameters
        ----------
        E : ndarray, shape (2 nstates, 2 nstates)
            ``expm(augmented() * h)``.

        Returns
        -------
        ndarray, shape (nstates, nstates)
            ``Phi(h)``.
        """
        n = self.nstates
        return E[:n, :n] + E[:n, n:] @ self.A1

    def __repr__(self) -> str:
        src = "from_matrices" if self.B is None else f"ninputs={self.ninputs}"
        return f"SampledDataSystem(nstates={self.nstates}, {src})"
