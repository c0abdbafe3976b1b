"""A new certificate form in one file: holds switching among a finite set of lengths.

A controller that is late now and then holds its gain for either its period
or one of a few longer lengths. The samples obey ``x_{k+1} = Phi(h_k) x_k``
with ``h_k`` from the set; one ``P > 0`` with

    Phi(h)^T P Phi(h) - P < 0   for every h of the set

proves stability for every sequence of those holds. This is the walk-through
of the docs page "Adding a certificate": the LMIs, the form's specification
(registered once), the certificate function and its numpy re-check.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

import sampledata as sd
from sampledata.lmi.solve import DEFAULT_MARGIN, definiteness_margin, solve_congruences


def _decrease(loop: sd.HeldLoop, h: float, P: np.ndarray) -> np.ndarray:
    Phi = loop.lifted_matrix(h)
    return Phi.T @ P @ Phi - P


def _verify(norm, cert, mats, margin, budget):
    # the margin of every inequality, for P of unit norm in the normalised coordinates
    P = mats["P"] / np.linalg.norm(mats["P"], 2)
    got = definiteness_margin([-P] + [_decrease(norm.system, norm.time(h), P) for h in cert.grid])
    return (sd.Status.CERTIFIED if got >= margin else sd.Status.NOT_VERIFIED), got


FINITE_HOLDS = sd.Form.register(sd.Form(
    "FINITE_HOLDS",
    claim="common quadratic Lyapunov function of the samples: stability for every sequence of holds drawn from the "
          "certificate's grid (the longest is {delta}), and no other holds",
    rate_powers={"P": 0},  # x^T P x does not depend on the time unit
    applies_to="a static gain (SampledDataSystem) without reaction delay",
    certificate="finite_holds_certificate", search="none: the set of holds is the question",
    verify=_verify, normalise=sd.scaling.normalise))


def finite_holds_certificate(sys: sd.SampledDataSystem, holds: Sequence[float], *,
                             margin: float = DEFAULT_MARGIN) -> sd.Certificate:
    """Certificate that every sequence of holds drawn from `holds` is stable.

    Parameters
    ----------
    sys : SampledDataSystem
    holds : sequence of float
        The hold lengths, each > 0.
    margin : float, optional
        Verified margin of every inequality, ``P`` scaled to unit norm.

    Returns
    -------
    Certificate
        ``form`` is ``FINITE_HOLDS``, ``grid`` the holds.
    """
    holds = tuple(sorted(sd.validation.as_positive(h, "holds") for h in holds))
    norm = sd.scaling.normalise(sys)  # unit- and coordinate-free, like every form
    n = sys.nstates
    I = np.eye(n)
    blocks = [[(norm.system.lifted_matrix(norm.time(h)), norm.system.lifted_matrix(norm.time(h)), 1.0),
               (I, I, -1.0)] for h in holds]
    failure, stats, _, P = solve_congruences(blocks, n, "CLARABEL")
    if failure is not None or P is None:
        return sd.Certificate(failure or sd.Status.SOLVER_FAILED, max(holds), stats=stats, form=FINITE_HOLDS)
    cert = sd.Certificate(sd.Status.NOT_VERIFIED, norm.time(max(holds)), stats=stats, form=FINITE_HOLDS,
                          grid=tuple(norm.time(h) for h in holds), matrices={"P": P / np.linalg.norm(P, 2)})
    cert = norm.restore(cert, max(holds))  # P back in the user's coordinates, the grid in seconds
    # the solver only proposed P: its form's own check decides
    return sd.verify_certificate(sys, cert, margin=margin)


def main() -> dict[str, object]:
    plant = sd.SampledDataSystem.from_matrices([[0.0, 1.0], [0.0, -0.1]], [[0.0, 0.0], [-0.375, -1.15]])
    # the classic loop: periodic holds are stable up to 1.7294 s
    return {"cert": finite_holds_certificate(plant, [0.5, 1.6]),
            "too_long": finite_holds_certificate(plant, [0.5, 1.8])}


if __name__ == "__main__":
    for key, value in main().items():
        print(key, value, sep=": ")
