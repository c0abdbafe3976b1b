"""Any certified result checked again from its evidence alone: a certificate by its form, the rest by their own.

A :class:`~sampledata.Certificate` is checked by its form's verification in
the normalised coordinates; a safe set, a guaranteed cost or a synthesis
(:class:`~sampledata.Verifiable`) by its :meth:`~sampledata.Verifiable.recheck`,
which checks the certificates it carries and recomputes what follows from
them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, TypeVar, cast

import control
import numpy as np
from numpy.typing import NDArray

from ..options import DEFAULTS
from ..errors import InvalidValueError
from ..multirate import MultirateLoop
from ..results import Certificate, Status, Verifiable
from ..system import SampledDataSystem
from ..validation import as_count, as_positive
from .._blas import one_blas_thread

# closed_by and synthesis_certificate serve the syntheses' own recheck methods: not part of the namespace
__all__ = ["verify_certificate"]

Checked = TypeVar("Checked", Certificate, Verifiable)


@one_blas_thread
def verify_certificate(loop: Any, cert: Checked, *, margin: float = DEFAULTS.margin,
                       budget: int = DEFAULTS.budget) -> Checked:
    """Check a certified result again for `loop`, in numpy, from its evidence alone.

    Nothing of the solve is trusted. A :class:`~sampledata.Certificate`'s
    matrices are taken to its form's normalised coordinates
    (``cert.form.normalise``) and its inequalities checked there with
    `margin` (``cert.form.verify``). A :class:`~sampledata.SafeSet`,
    :class:`~sampledata.GuaranteedCost`, :class:`~sampledata.LiftedSynthesis`,
    :class:`~sampledata.LKSynthesis`, :class:`~sampledata.RandomHoldSynthesis`
    or :class:`~sampledata.HoldDesign` checks its certificates so and
    recomputes what it claims from them (levels, bounds, enclosures): it
    stays certified only if no claim exceeds what the fresh check proves.
    Use it on a result that was stored, sent between processes, edited, or
    computed for another loop.

    Parameters
    ----------
    loop : SampledDataSystem, DigitalLoop, LoopSet or control.StateSpace
        The loop the result claims stability of; for a synthesis, the plant
        its gain closes (or that closed loop, whose gain must be the result's).
    cert : Certificate or Verifiable
        With its evidence (matrices in the user's coordinates).
    margin : float, optional
        The margin to demand, as in the function that computed it.
    budget : int, optional
        Interval splits of a check.

    Returns
    -------
    Certificate or Verifiable
        `cert` with the status (and a certificate's margin) of this check:
        ``CERTIFIED`` only if its evidence passes; a certificate without
        matrices comes back ``NOT_VERIFIED`` with margin ``-inf``.

    Raises
    ------
    InvalidValueError
        When `cert` has no form or no evidence, or a matrix whose shape does not fit `loop`.
    """
    margin = as_positive(margin, "margin")
    budget = as_count(budget, "budget", 2)
    if isinstance(cert, Verifiable):
        return cast(Checked, cert.recheck(loop, margin=margin, budget=budget))
    if not isinstance(cert, Certificate):
        raise InvalidValueError(f"cert must be a Certificate or a Verifiable result (a safe set, a guaranteed cost, "
                                f"a synthesis); got {type(cert).__name__}")
    if cert.form is None:
        raise InvalidValueError("cert has no form: there is nothing to verify it by")
    if not cert.matrices:
        return dataclasses.replace(cert, status=Status.NOT_VERIFIED, margin=-math.inf, spent=None)
    norm = cert.form.normalise(loop)
    # a multirate certificate's matrix omits the instruction's own held input: at least the plant's state
    size = norm.system.system.nstates if isinstance(norm.system, MultirateLoop) else norm.system.nstates
    for name, M in cert.matrices.items():
        if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] < size:
            raise InvalidValueError(f"cert.matrices[{name!r}] has shape {M.shape}; expected square, at least "
                                    f"({size}, {size}) for this loop")
    mats = norm.normalised_matrices(cert)
    status, got = cert.form.verify(norm, cert, mats, margin, budget)
    # a fresh check's undecided status is its own splits' (spent=None: Certificate says SPLITS)
    return dataclasses.replace(cert, status=status, margin=got, spent=None)


def closed_by(loop: Any, K: NDArray[np.float64]) -> SampledDataSystem:
    """The loop a synthesis's gain closes: a plant closed by `K`, or a closed loop whose gain must be `K`.

    Parameters
    ----------
    loop : control.StateSpace or SampledDataSystem
    K : ndarray, shape (ninputs, nstates)

    Returns
    -------
    SampledDataSystem
    """
    if isinstance(loop, SampledDataSystem):
        if loop.K is None or loop.K.shape != K.shape or not np.array_equal(loop.K, K):
            raise InvalidValueError("loop is a closed loop whose gain is not the synthesis's K: pass the plant, or "
                                    "SampledDataSystem(plant, result.K)")
        return loop
    if not isinstance(loop, control.StateSpace):
        raise InvalidValueError(f"loop must be the plant (a control.StateSpace) of the synthesis; got "
                                f"{type(loop).__name__}")
    return SampledDataSystem(loop, K)


def synthesis_certificate(loop: Any, K: NDArray[np.float64] | None, cert: Certificate, margin: float,
                          budget: int) -> Certificate:
    """A synthesis's certificate checked again for the loop its gain closes.

    Parameters
    ----------
    loop : control.StateSpace or SampledDataSystem
        As for :func:`closed_by`.
    K : ndarray or None
        The synthesis's gain; None for a design that failed.
    cert : Certificate
    margin : float
    budget : int

    Returns
    -------
    Certificate
        Without a gain, `cert` as it is (never certified: ``NOT_VERIFIED`` if it said so).
    """
    if K is None:
        return dataclasses.replace(cert, status=Status.NOT_VERIFIED, spent=None) if cert.certified else cert
    return verify_certificate(closed_by(loop, K), cert, margin=margin, budget=budget)
