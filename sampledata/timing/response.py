"""The exact response of a held loop to any sequence of holds and reaction delays.

The loop samples at ``t_k``, computes ``u_k = L z_k`` and holds it; with a
reaction delay ``tau_k`` the instruction acts from ``t_k + tau_k`` until a
later one acts. :func:`held_response` gives the exact response (intersample
included) for any holds and delays, as python-control's ``TimeResponseData``.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidValueError
from ..loop import HeldLoop, augmented_matrix
from ..results import Summarised
from ..specs import Delay
from ..validation import as_real_array
from .._blas import one_blas_thread

__all__ = ["held_response", "HeldResponse"]


def _count(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


class HeldResponse(Summarised, control.TimeResponseData):
    """python-control's ``TimeResponseData`` of a held loop, with its holds, printed as a short summary.

    Parameters
    ----------
    *args, **kwargs
        Those of ``control.TimeResponseData``.
    holds : ndarray, shape (K,)
    reaction_delay : ndarray, shape (K,)

    Attributes
    ----------
    holds : ndarray, shape (K,)
        The holds (s); the samples are their running sums from 0.
    reaction_delay : ndarray, shape (K,)
        Each instruction's delay (s).
    """

    def __init__(self, *args, holds: NDArray[np.float64], reaction_delay: NDArray[np.float64], **kwargs):
        super().__init__(*args, **kwargs)
        self.holds = holds
        self.reaction_delay = reaction_delay

    def summary(self) -> str:
        """The holds, the time span and the state's norm at the first and last sample.

        Returns
        -------
        str
        """
        x = np.asarray(self.states)
        delay = f", reaction delays {self.reaction_delay.min():g} to {self.reaction_delay.max():g} s" \
            if self.reaction_delay.any() else ""
        return (f"HeldResponse: {self.holds.size} holds of {self.holds.min():g} to {self.holds.max():g} s over "
                f"{float(self.time[-1]):g} s{delay}; {_count(x.shape[0], 'state')}, "
                f"{_count(np.asarray(self.inputs).shape[0], 'input')}; "
                f"|x| {float(np.linalg.norm(x[:, 0])):.3g} at t = 0, {float(np.linalg.norm(x[:, -1])):.3g} at the "
                "last sample")



@one_blas_thread
def held_response(loop: HeldLoop, holds: ArrayLike, x0: ArrayLike, *, reaction_delay: ArrayLike = 0.0,
                  points_per_hold: int = 16) -> HeldResponse:
    """The exact response of a held loop to a sequence of holds and reaction delays.

    The loop samples at ``t_0 = 0`` and ``t_{k+1} = t_k + holds[k]``; the
    instruction ``u_k = L z(t_k)`` acts from ``t_k + reaction_delay[k]`` until
    a later instruction acts (the latest computed one that has acted); the
    input is zero before the first acts. A digital controller's state steps at
    every sample.

    Parameters
    ----------
    loop : SampledDataSystem or DigitalLoop
        Built from a plant (its ``B`` is needed).
    holds : array_like, shape (K,)
        The holds, each > 0.
    x0 : array_like, shape (nstates,)
        The sampled state at ``t_0`` (plant states, then a controller's).
    reaction_delay : float, Delay.constant or array_like, shape (K,), optional
        Each instruction's delay, >= 0.
    points_per_hold : int, optional
        Output instants per piece of constant input (at least 2).

    Returns
    -------
    HeldResponse
        A ``control.TimeResponseData``: ``time``, ``outputs`` and ``states``
        the plant's states, ``inputs`` the acting input; the samples ``t_k`` are
        among the instants. It prints as a summary.
    """
    h = as_real_array(holds, "holds")
    if h.ndim > 1:
        raise InvalidValueError(f"holds has shape {h.shape}; expected one hold after another, shape (K,)")
    h = h.ravel()
    if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise InvalidValueError(f"holds must be a non-empty sequence of finite values > 0; got {holds!r}")
    K = h.size
    if isinstance(reaction_delay, Delay):
        if reaction_delay.kind != "constant":
            raise InvalidValueError("held_response takes a constant delay or one delay per hold as reaction_delay; "
                                    f"got {reaction_delay!r} (draw the delays first)")
        reaction_delay = reaction_delay.lo
    tau = as_real_array(reaction_delay, "reaction_delay")
    if tau.ndim > 1:
        raise InvalidValueError(f"reaction_delay has shape {tau.shape}; expected a scalar or shape ({K},)")
    tau = tau.ravel()
    if np.ndim(reaction_delay) == 0:
        tau = np.full(K, tau[0])
    if tau.shape != (K,) or not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise InvalidValueError(f"reaction_delay must be >= 0, a scalar or one per hold (shape ({K},)); "
                                f"got shape {np.shape(reaction_delay)}")
    if isinstance(points_per_hold, bool) or not isinstance(points_per_hold, (int, np.integer)) or points_per_hold < 2:
        raise InvalidValueError(f"points_per_hold must be an integer >= 2; got {points_per_hold!r}")
    B, L = loop.held_input("a simulation")
    n, m = B.shape
    z = as_real_array(x0, "x0").ravel()
    if z.shape != (loop.nstates,):
        raise InvalidValueError(f"x0 has shape {np.shape(x0)}; expected ({loop.nstates},)")
    if not np.all(np.isfinite(z)):
        raise InvalidValueError(f"x0 must be finite; got {x0!r}")
    update = loop.closed_map(np.eye(n), np.zeros((n, m)))  # the controller's step at a sample; x unchanged
    samples = np.concatenate([[0.0], np.cumsum(h)])
    acts = samples[:K] + tau
    M = augmented_matrix(loop.A)
    events = np.unique(np.concatenate([samples, acts[acts < samples[-1]]]))
    instructions: list[NDArray[np.float64]] = []
    pending: list[int] = []  # computed, not yet acting
    u, acting = np.zeros(m), -1
    times, xs, us = [], [], []
    for t0, t1 in zip(events[:-1], events[1:]):
        if len(instructions) < K and samples[len(instructions)] == t0:  # a sample: the instruction, the step
            pending.append(len(instructions))
            instructions.append(L @ z)
            z = update @ z
        # the latest computed instruction whose action time has come acts; an overtaken one never does
        due = [j for j in pending if acts[j] <= t0]
        if due:
            pending = [j for j in pending if acts[j] > t0]
            if max(due) > acting:
                acting = max(due)
                u = instructions[acting]
        Bu = B @ u
        for s in np.linspace(0.0, t1 - t0, points_per_hold, endpoint=False):
            times.append(t0 + s)
            xs.append(_flow(M, s, z[:n], Bu))
            us.append(u)
        z = np.concatenate([_flow(M, t1 - t0, z[:n], Bu), z[n:]])
    times.append(samples[-1])
    xs.append(z[:n])
    us.append(u)
    X = np.array(xs).T
    names = list(getattr(loop, "state_labels", ()) or [])
    labels = names[:n] if len(names) >= n else [f"x[{i}]" for i in range(n)]
    return HeldResponse(np.array(times), X, X, np.array(us).T, output_labels=labels, state_labels=labels,
                        input_labels=[f"u[{i}]" for i in range(m)], title="held loop", sysname="held loop",
                        holds=h, reaction_delay=tau)


def _flow(M: NDArray[np.float64], s: float, x: NDArray[np.float64], Bu: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x(s)`` from ``x(0)`` under the constant input ``B u``: ``e^{As} x + int_0^s e^{At} dt B u``."""
    E = scipy.linalg.expm(M * s)
    n = x.size
    return E[:n, :n] @ x + E[:n, n:] @ Bu


