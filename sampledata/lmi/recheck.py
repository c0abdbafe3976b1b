"""Any certificate checked again from its matrices alone, by its form's own verification."""

from __future__ import annotations

import dataclasses
import math


from ..options import DEFAULTS
from ..errors import InvalidValueError
from ..loop import HeldLoop
from ..results import Certificate, Status
from ..validation import as_count, as_positive

__all__ = ["verify_certificate"]


def verify_certificate(loop: HeldLoop, cert: Certificate, *, margin: float = DEFAULTS.margin,
                       budget: int = DEFAULTS.budget) -> Certificate:
    """Check a certificate's matrices for `loop` again, in numpy, as its form says.

    Nothing of the solve is trusted: the matrices are taken to the form's
    normalised coordinates (``cert.form.normalise``) and its inequalities are
    checked there with `margin` (``cert.form.verify``). Use it on a
    certificate that was stored, sent between processes, edited, or computed
    for another loop.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
        The loop the certificate claims stability of.
    cert : Certificate
        With a form and its matrices (in the user's coordinates).
    margin : float, optional
        The margin to demand, as in the function that computed the form.
    budget : int, optional
        Interval splits of a lifted form's check.

    Returns
    -------
    Certificate
        `cert` with the status and margin of this check: ``CERTIFIED`` only
        if the matrices pass it; a certificate without matrices comes back
        ``NOT_VERIFIED`` with margin ``-inf``.

    Raises
    ------
    InvalidValueError
        When `cert` has no form, or a matrix whose shape does not fit `loop`.
    """
    if not isinstance(cert, Certificate):
        raise InvalidValueError(f"cert must be a Certificate; got {type(cert).__name__}")
    if cert.form is None:
        raise InvalidValueError("cert has no form: there is nothing to verify it by")
    margin = as_positive(margin, "margin")
    budget = as_count(budget, "budget", 2)
    if not cert.matrices:
        return dataclasses.replace(cert, status=Status.NOT_VERIFIED, margin=-math.inf)
    norm = cert.form.normalise(loop)
    size = norm.system.nstates
    for name, M in cert.matrices.items():
        if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] < size:
            raise InvalidValueError(f"cert.matrices[{name!r}] has shape {M.shape}; expected square, at least "
                                    f"({size}, {size}) for this loop")
    mats = norm.normalised_matrices(cert)
    status, got = cert.form.verify(norm, cert, mats, margin, budget)
    return dataclasses.replace(cert, status=status, margin=got)
