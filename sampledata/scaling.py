"""Balanced coordinates and the loop's own time unit, by exact powers of two.

Solvers stop at absolute tolerances and the numpy re-checks demand absolute
margins, so a certificate computed in the user's units would depend on the
time unit and the state coordinates. Every certificate and search therefore
works on the normalised loop ``x = D z``, ``s = c t``::

    z' = (D^-1 A D / c) z + (D^-1 A1 D / c) z_k,    holds c * h,

with ``D`` diagonal (LAPACK's balancing of ``|A| + |A1|``) and ``c`` the
largest power of two at most an eighth of the larger of the balanced matrices'
norms (``D`` is a power of two too). The eighth is measured, not derived:
SCS stops inaccurate on the Prop. 2 supremum SDP of the 39-state ring after
15 s at c = 4; at an eighth rather than a quarter it needs 1,600 iterations
instead of 2,250 on the 199-state ring (164 s against 250 s), 400 instead of
475 on the 39-state ring, with the same limits. Such
scalings are exact in floating point: the normalised LMIs are, entry by entry,
exactly a diagonal congruence of the user's, so a certificate verified in one
set of coordinates is verified in the other, and the matrices are handed back
in the user's coordinates by :meth:`Normalisation.restore`.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any, Generic, Mapping, TypeVar

import numpy as np
from numpy.typing import NDArray

from ._balance import balancing
from .errors import InvalidValueError
from .digital import require_static
from .loop import HeldLoop
from .results import Certificate
from .system import SampledDataSystem

__all__ = ["Normalisation", "normalise", "time_unit"]

def _powers(cert: Certificate) -> Mapping[str, int]:
    """The rate powers of a certificate's matrices, from its form; no form or an unknown matrix is an error."""
    if cert.form is None:
        raise InvalidValueError("a certificate without a form has no rate powers: its matrices cannot be rescaled")
    return cert.form.powers(cert.matrices)


Loop = TypeVar("Loop", bound=HeldLoop)


@dataclass(frozen=True, eq=False)
class Normalisation(Generic[Loop]):
    """The loop in balanced coordinates and its own time unit.

    Attributes
    ----------
    system : HeldLoop
        The normalised loop in ``z = D^-1 x`` and ``s = c t``.
    d : ndarray, shape (nstates,)
        Diagonal of ``D`` (powers of two).
    c : float
        Rate scale (a power of two): a hold of ``h`` seconds is ``c h`` units.
    """

    system: Loop
    d: NDArray[np.float64]
    c: float

    def time(self, t: float) -> float:
        """A duration in the normalised time unit (exact).

        Parameters
        ----------
        t : float
            Seconds.

        Returns
        -------
        float
            ``c t``.
        """
        return t * self.c

    def matrix(self, M: NDArray[np.float64], rate_power: int) -> NDArray[np.float64]:
        """A normalised certificate matrix in the user's coordinates (exact).

        Parameters
        ----------
        M : ndarray, shape (N, N), N >= nstates
            In normalised coordinates (states past the plant's, such as a
            pending instruction, are not rescaled).
        rate_power : int
            Its power of the time scale (``Form.rate_powers``).

        Returns
        -------
        ndarray
            ``c**rate_power D^-1 M D^-1``.
        """
        d = self._padded(M)
        return (self.c ** rate_power) * (M / d[:, None] / d[None, :])

    def normalised(self, M: NDArray[np.float64], rate_power: int) -> NDArray[np.float64]:
        """A user-coordinate certificate matrix in the normalised coordinates (exact).

        Parameters
        ----------
        M : ndarray, shape (N, N), N >= nstates
            In the user's coordinates (as in :meth:`matrix`).
        rate_power : int
            Its power of the time scale (``Form.rate_powers``).

        Returns
        -------
        ndarray
            The inverse of :meth:`matrix`.
        """
        d = self._padded(M)
        return (self.c ** -rate_power) * (M * d[:, None] * d[None, :])

    def _padded(self, M: NDArray[np.float64]) -> NDArray[np.float64]:
        # states beyond the plant's (a pending instruction) keep their units: only the plant is balanced
        return np.concatenate([self.d, np.ones(M.shape[0] - self.d.size)])

    def normalised_matrices(self, cert: Certificate) -> dict[str, NDArray[np.float64]]:
        """A certificate's matrices in the coordinates its margin was verified in.

        Parameters
        ----------
        cert : Certificate
            A certificate of this normalisation's loop, in the user's coordinates.

        Returns
        -------
        dict of str to ndarray
        """
        powers = _powers(cert)
        return {k: self.normalised(M, powers[k]) for k, M in cert.matrices.items()}

    def restore(self, cert: Certificate, delta: float, reaction_delay: float = 0.0) -> Certificate:
        """A certificate of the normalised loop as one of the user's loop.

        The margin stays the one verified in normalised coordinates, where it
        means the same for every time unit and state scaling.

        Parameters
        ----------
        cert : Certificate
            Of the normalised loop.
        delta : float
            Its hold bound in seconds.
        reaction_delay : float, optional
            Its reaction delay in seconds.

        Returns
        -------
        Certificate
            The same certificate with the matrices in the user's coordinates and
            every field of its class's ``TIME_FIELDS`` in seconds.
        """
        powers = _powers(cert) if cert.matrices else {}
        mats = {k: self.matrix(M, powers[k]) for k, M in cert.matrices.items()}
        times: dict[str, Any] = {name: self.seconds(getattr(cert, name)) for name in type(cert).TIME_FIELDS}
        return dataclasses.replace(cert, delta=delta, matrices=mats, reaction_delay=reaction_delay, **times)

    def seconds(self, value: float | tuple[float, ...]) -> float | tuple[float, ...]:
        """A time (or a tuple of times) of the normalised loop in seconds: exact, ``c`` being a power of two.

        Parameters
        ----------
        value : float or tuple of float
            In the normalised time unit.

        Returns
        -------
        float or tuple of float
            ``value / c``.
        """
        return tuple(v / self.c for v in value) if isinstance(value, tuple) else value / self.c


def time_unit(sys: SampledDataSystem) -> float:
    """The loop's own time unit.

    Parameters
    ----------
    sys : SampledDataSystem

    Returns
    -------
    float
        ``1 / c`` seconds (see :func:`normalise`); a :class:`~sampledata.DigitalLoop`
        gives its own (``DigitalLoop.time_unit``).
    """
    return sys.time_unit()


@functools.lru_cache(maxsize=32)
def normalise(sys: SampledDataSystem, *, balance: bool = True, per_unit: float = 0.125
              ) -> Normalisation[SampledDataSystem]:
    """Balanced, time-normalised copy of `sys`, cached per system object.

    Parameters
    ----------
    sys : SampledDataSystem
    balance : bool, optional
        False keeps the states (Prop. 4 measures its gain in the user's states).
    per_unit : float, optional
        ``c`` is the largest power of two at most `per_unit` times the larger
        balanced norm of ``A`` and ``A1`` (module notes). Prop. 4 uses 1: its ``+ I`` fixes an
        absolute scale, and at ``c = 1/4`` Clarabel stops inaccurate on the
        classic example at 1.61 s where it solves at ``c = 1``.

    Returns
    -------
    Normalisation
    """
    require_static(sys, "the normalised loop of a static-gain form")
    d, c = balancing(sys.A, sys.A1, balance=balance, per_unit=per_unit)
    d.setflags(write=False)
    return Normalisation(rescaled(sys, d, c), d, c)


def rescaled(sys: SampledDataSystem, d: NDArray[np.float64], c: float) -> SampledDataSystem:
    """`sys` in the coordinates ``z = D^-1 x`` and the time ``s = c t`` (exact for powers of two).

    Parameters
    ----------
    sys : SampledDataSystem
    d : ndarray, shape (nstates,)
        Diagonal of ``D``.
    c : float
        Rate scale.

    Returns
    -------
    SampledDataSystem
    """
    def similar(M):
        return M / d[:, None] * d[None, :]

    A_n, A1_n = similar(sys.A) / c, similar(sys.A1) / c
    B_n = None if sys.B is None else sys.B / d[:, None] / c
    K_n = None if sys.K is None else sys.K * d[None, :]
    for M in (A_n, A1_n, B_n, K_n):
        if M is not None:
            M.setflags(write=False)
    out = SampledDataSystem.__new__(SampledDataSystem)
    out._set(A_n, A1_n, B_n, K_n, sys.state_labels if len(sys.state_labels) == sys.nstates else ())
    return out
