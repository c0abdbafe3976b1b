"""Frozen result objects that carry their own evidence."""

from __future__ import annotations

import abc
import enum
import html
import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, Mapping

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidTypeError, InvalidValueError
from .forms import Form

__all__ = [
    "Summarised",
    "Result",
    "Verifiable",
    "AnswerKind",
    "Verdict",
    "Status",
    "Form",
    "LyapunovForm",
    "LimitReason",
    "Spent",
    "ProbeKind",
    "SolverStats",
    "Certificate",
    "Probe",
    "CertifiedHoldLimit",
    "LyapunovBound",
    "StabilityMap",
    "PeriodicHoldLimit",
    "UltimateBound",
]


class Summarised(abc.ABC):
    """A result that prints as a summary of a few lines; its evidence stays in its attributes.

    ``str()`` and ``repr()`` give :meth:`summary`; notebooks show it as HTML.
    """

    @abc.abstractmethod
    def summary(self) -> str:
        """What was asked, the answer, its status and claim, and the time spent, in a few lines.

        Returns
        -------
        str
        """

    def __str__(self) -> str:
        return self.summary()

    def __repr__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return f"<pre>{html.escape(self.summary())}</pre>"


class AnswerKind(enum.Enum):
    """What kind of answer a result is (every result's ``kind``); ``kind.message`` says what it promises."""

    CERTIFIED = "certified: a verified inequality proves it (re-checked in numpy from the returned matrices)"
    EXACT = "exact: computed without approximation beyond floating point"
    BOUNDED = "bounded: a proved enclosure [lower, upper] contains the true value"
    ESTIMATED = "estimated: an approximation, a search or a statistic; not a proof"
    SIMULATED = "simulated: what simulations showed; not a proof"
    NONE = "no claim: nothing was proved"

    @property
    def message(self) -> str:
        return self.value


class Verdict(enum.Enum):
    """The verdict of an enclosure on stability; ``verdict.message`` explains it."""

    STABLE = "stable: the enclosure lies below the threshold (proved)"
    UNSTABLE = "unstable: the enclosure reaches the threshold, or the moment is proved infinite (proved)"
    UNDECIDED = "undecided: the enclosure contains the threshold, or its upper end is not bounded"

    @property
    def message(self) -> str:
        return self.value


class Result(Summarised):
    """A result of the package: a summary and the kind of its answer (``kind``).

    ``kind`` is ``AnswerKind.CERTIFIED`` exactly when the result is ``certified``
    (a verified inequality), ``NONE`` otherwise; results of another kind say so.
    """

    @property
    def kind(self) -> "AnswerKind":
        """The kind of the answer (:class:`AnswerKind`)."""
        return AnswerKind.CERTIFIED if getattr(self, "certified", False) else AnswerKind.NONE


class Verifiable(abc.ABC):
    """A result whose evidence :func:`~sampledata.verify_certificate` checks again.

    Safe sets, guaranteed costs and the syntheses implement :meth:`recheck`;
    a :class:`Certificate` is checked by its form instead.
    """

    @abc.abstractmethod
    def recheck(self, loop: Any, *, margin: float, budget: int) -> "Verifiable":
        """This result with the status of a fresh check of its evidence for `loop`; nothing of the solve is trusted.

        Parameters
        ----------
        loop : SampledDataSystem or control.StateSpace
            The loop it claims something of (a synthesis: the plant its gain closes).
        margin : float
            The margin to demand of the certificates' inequalities.
        budget : int
            Interval splits per check.

        Returns
        -------
        Verifiable
            The same result, certified only if every claim it makes passes.
        """


def _seconds(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.3g} s"


class Status(enum.Enum):
    """Outcome of a certificate attempt; ``status.message`` explains it."""

    CERTIFIED = "certified: the LMIs hold for the returned matrices, re-checked in numpy with the stated margin"
    NOT_FEASIBLE = "not certified: the solver found the LMIs infeasible at this hold length"
    INACCURATE = "not certified: the solver stopped with an inaccurate solution, which is never trusted"
    NOT_VERIFIED = "not certified: the solver reported success, but the returned matrices fail the numpy re-check"
    SOLVER_FAILED = "not certified: the solver failed (numerical error or unsupported problem)"
    UNSTABLE_LOOP = "not certified: the continuous closed loop A + A1 is not Hurwitz, so no hold length is certifiable"
    NO_STABLE_HOLD = ("not certified: the exact periodic analysis finds no stable hold length in the bracket "
                      "(with a reaction delay the loop can be unstable for every hold although A + A1 is Hurwitz)")
    BUDGET_SPENT = "not certified: the search or the interval check spent its budget before it could decide"

    @property
    def message(self) -> str:
        return self.value

    @property
    def certified(self) -> bool:
        return self is Status.CERTIFIED


class Spent(str, enum.Enum):
    """Which budget a ``BUDGET_SPENT`` certificate ran out of (compares equal to its value)."""

    SPLITS = "splits"  # an interval check's splits (``budget``): more of them may decide
    TIME = "time"      # a search's ``time_limit``: nothing was certified before it ran out

    @property
    def message(self) -> str:
        return {"splits": "not certified: the interval check spent its splits (budget) before it could decide",
                "time": "not certified: the time limit ran out before the search certified any hold"}[self.value]


class LyapunovForm(str, enum.Enum):
    """Which Lyapunov equation Prop. 1's ``P`` solves (compares equal to its value, ``"paper"`` or ``"transposed"``)."""

    PAPER = "paper"
    TRANSPOSED = "transposed"

    @property
    def message(self) -> str:
        return {"paper": "Acl P + P Acl^T = -Q, as the paper writes it",
                "transposed": "Acl^T P + P Acl = -Q, for which V(x) = x^T P x decreases along Acl"}[self.value]


class LimitReason(enum.Enum):
    """Why an exact periodic hold limit has its value."""

    CROSSING = "the first hold length where the lifted spectral radius reaches 1"
    UNSTABLE_LOOP = "the continuous closed loop A + A1 is not Hurwitz: holds of every small length are unstable"
    UNSTABLE_FROM_START = "the loop is unstable already at the smallest hold examined"
    SCAN_CAP = "no crossing up to h_max: the limit is at least h_max (a bound, not infinity)"

    @property
    def message(self) -> str:
        return self.value


def _frozen_arrays(mats: Mapping[str, NDArray[np.float64]]) -> Mapping[str, NDArray[np.float64]]:
    out = {}
    for key, val in mats.items():
        arr = np.array(val, dtype=float)
        arr.setflags(write=False)
        out[key] = arr
    return MappingProxyType(out)


@dataclass(frozen=True, repr=False)
class SolverStats(Summarised):
    """What the solver reported, as cvxpy's ``SolverStats`` plus the raw status."""

    solver: str
    raw_status: str
    solve_time: float | None = None
    setup_time: float | None = None
    num_iters: int | None = None
    wall_time: float | None = None

    def summary(self) -> str:
        """The solver, its status, iterations and time in one line.

        Returns
        -------
        str
        """
        parts = [f"{self.solver} {self.raw_status}"]
        if self.num_iters is not None:
            parts.append(f"{self.num_iters} iterations")
        if self.wall_time is not None or self.solve_time is not None:
            parts.append(_seconds(self.wall_time if self.wall_time is not None else self.solve_time))
        return "SolverStats(" + ", ".join(parts) + ")"


@dataclass(frozen=True, repr=False)
class Certificate(Result):
    """A certificate attempt at one hold length: Prop. 2, a reaction-delay form, Prop. 4 or the lifted maps.

    Attributes
    ----------
    status : Status
        ``Status.CERTIFIED`` only when the matrices pass the numpy re-check.
    delta : float
        The longest hold the matrices were checked for.
    margin : float
        Verified margin: the smallest eigenvalue margin of the form's
        inequalities, computed in numpy in the normalised coordinates of
        :mod:`sampledata.scaling` after scaling the matrices to unit largest
        norm (the same number for every time unit and state scaling). ``nan``
        when there are no matrices.
    matrices : Mapping[str, ndarray]
        The form's matrices in the user's coordinates and time unit (Prop. 2:
        ``P``, ``U``, ``P2``, ``P3`` in the paper's full form).
    stats : SolverStats or None
        Solver statistics of the solve that produced the matrices.
    form : Form or None
        Which certificate this is; ``form.claim`` states what it covers.
        None only for results that never got as far as a form.
    reaction_delay : float
        The reaction delay Sigma of a delay form (0 otherwise).
    grid : tuple of float
        Hold lengths the lifted form's SDP used (empty for other forms).
    shortest_hold : float
        The shortest hold covered (0 except for ``Form.LIFTED_DIGITAL`` and ``Form.LIFTED_DELAY``).
    spent : Spent or None
        Which budget a ``BUDGET_SPENT`` certificate ran out of: ``Spent.SPLITS``
        (an interval check's, the default for that status) or ``Spent.TIME`` (a
        search's time limit); None for every other status.
    """

    status: Status
    delta: float
    margin: float = math.nan
    matrices: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    stats: SolverStats | None = None
    form: Form | None = None
    reaction_delay: float = 0.0
    grid: tuple[float, ...] = ()
    shortest_hold: float = 0.0
    spent: Spent | None = None
    #: Fields in seconds besides ``delta`` and ``reaction_delay`` (numbers or tuples of them): the normalised
    #: loop's values divided by its rate scale (:meth:`sampledata.scaling.Normalisation.restore`).
    TIME_FIELDS: ClassVar[tuple[str, ...]] = ("grid", "shortest_hold")

    def __post_init__(self) -> None:
        if not isinstance(self.status, Status):
            raise InvalidTypeError(f"status must be a Status; got {self.status!r}")
        if self.form is not None and not isinstance(self.form, Form):
            raise InvalidTypeError(f"form must be a Form or None; got {self.form!r}")
        if not self.delta >= 0:
            raise InvalidValueError(f"delta must be >= 0; got {self.delta}")
        object.__setattr__(self, "matrices", _frozen_arrays(self.matrices))
        object.__setattr__(self, "grid", tuple(float(h) for h in self.grid))
        if self.status is Status.BUDGET_SPENT:
            # only a search's time limit says TIME; every other undecided answer is an interval check's
            object.__setattr__(self, "spent", Spent(self.spent or Spent.SPLITS))
        elif self.spent is not None:
            raise InvalidValueError(f"spent is only for a BUDGET_SPENT certificate; got {self.spent!r} with "
                                    f"{self.status.name}")

    @property
    def certified(self) -> bool:
        return self.status is Status.CERTIFIED

    @property
    def message(self) -> str:
        """The status message; for ``BUDGET_SPENT``, the budget's (:class:`Spent`)."""
        return self.spent.message if self.spent is not None else self.status.message

    def claim_fields(self) -> dict[str, str]:
        """The numbers a form's claim template is filled with (a subclass adds its own).

        Returns
        -------
        dict of str to str
            ``delta``, ``reaction_delay`` and ``shortest_hold``, formatted.
        """
        return {"delta": f"{self.delta:g}", "reaction_delay": f"{self.reaction_delay:g}",
                "shortest_hold": f"{self.shortest_hold:g}"}

    @property
    def claim(self) -> str:
        """What a certified result covers, with its numbers; the status message otherwise."""
        if not self.certified or self.form is None:
            return self.message
        return self.form.claim.format_map(self.claim_fields())

    def summary(self) -> str:
        """The form, the hold, the status and claim, the verified margin and the solve, in a few lines.

        Returns
        -------
        str
        """
        name = self.form.title if self.form is not None else "no form"
        verdict = "certified" if self.certified else "not certified"
        lines = [f"{type(self).__name__} ({name}) at delta = {self.delta:g}: {verdict}"]
        lines.append(f"  {'claim' if self.certified else 'status'}: {self.claim}")
        evidence = [f"verified margin {self.margin:.3g}"] if math.isfinite(self.margin) else []
        if self.matrices:
            evidence.append("matrices " + ", ".join(f"{k} {v.shape[0]}x{v.shape[1]}" if v.ndim == 2 else k
                                                    for k, v in self.matrices.items()))
        if self.stats is not None:
            evidence.append(self.stats.summary())
        if evidence:
            lines.append("  " + "; ".join(evidence))
        return "\n".join(lines)


class ProbeKind(str, enum.Enum):
    """What one step of a hold-limit search did (compares equal to its value)."""

    SUPREMUM = "supremum"  # the solver's largest feasible delta from one SDP: a solver claim, not a certificate
    SOLVE = "solve"        # a certificate attempt at one delta
    RECHECK = "recheck"    # existing matrices re-checked in numpy at a new delta
    BUDGET = "budget"      # the search's time budget ran out here


@dataclass(frozen=True, repr=False)
class Probe(Summarised):
    """One step of a hold-limit search; ``kind`` says which (a :class:`ProbeKind`)."""

    delta: float
    kind: ProbeKind
    status: Status
    margin: float = math.nan
    stats: SolverStats | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", ProbeKind(self.kind))

    def summary(self) -> str:
        """The probe in one line.

        Returns
        -------
        str
        """
        margin = f", margin {self.margin:.3g}" if math.isfinite(self.margin) else ""
        return f"Probe({self.kind.value} at {self.delta:g}: {self.status.name.lower()}{margin})"


@dataclass(frozen=True, repr=False)
class CertifiedHoldLimit(Result):
    """Largest hold length with a verified certificate (Prop. 2, its delay forms, or the lifted maps) on a grid.

    Attributes
    ----------
    delta : float
        Largest grid point ``k * resolution`` with a verified certificate
        (``0.0`` when none).
    certificate : Certificate
        The certificate at `delta` (status not certified when ``delta == 0``).
    probes : tuple of Probe
        Every solve and re-check of the search, in order.
    resolution : float
        Grid spacing.
    upper : float
        Sound upper bracket used: the exact periodic hold limit (or ``h_max``).
    supremum : float
        The solver's estimate of the supremum of certifiable delta (``nan``
        when the search bisected instead).
    wall_time : float
        Seconds spent.
    """

    delta: float
    certificate: Certificate
    probes: tuple[Probe, ...]
    resolution: float
    upper: float
    supremum: float = math.nan
    wall_time: float = math.nan

    @property
    def certified(self) -> bool:
        return self.certificate.certified

    @property
    def spent(self) -> bool:
        """Whether the time limit stopped the search (`delta` is then what was certified by then)."""
        return any(p.kind is ProbeKind.BUDGET for p in self.probes)

    def summary(self) -> str:
        """The limit, its claim, the search's bracket, probes and time, in a few lines.

        Returns
        -------
        str
        """
        cert = self.certificate
        name = cert.form.title if cert.form is not None else "no form"
        if self.certified:
            head = f"{self.delta:g} certified ({name}) on the {self.resolution:g} grid"
            claim = f"  claim: {cert.claim}"
        else:
            head = f"nothing certified ({name})"
            claim = f"  status: {cert.message}"
        kinds: dict[str, int] = {}
        for p in self.probes:
            kinds[p.kind.value] = kinds.get(p.kind.value, 0) + 1
        steps = ", ".join(f"{k} {n}" for k, n in kinds.items())
        time = f"; {_seconds(self.wall_time)}" if math.isfinite(self.wall_time) else ""
        return "\n".join([f"{type(self).__name__}: {head}", claim,
                          f"  upper bracket (exact periodic limit) {self.upper:g}; {len(self.probes)} probes "
                          f"({steps}){time}"])

    def plot(self, ax=None):
        """Every probe of the search: hold length against its verified margin, certified or not.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.

        Returns
        -------
        matplotlib Axes
        """
        ax = _new_axes(ax)
        ok = [p for p in self.probes if p.status.certified and math.isfinite(p.margin)]
        bad = [p for p in self.probes if not p.status.certified]
        ax.plot([p.delta for p in ok], [p.margin for p in ok], "o", color="tab:green", label="certified")
        ax.plot([p.delta for p in bad], [0.0] * len(bad), "x", color="tab:red", label="not certified")
        ax.axvline(self.delta, color="0.3", ls="--", lw=0.8, label=f"limit {self.delta:g}")
        ax.axvline(self.upper, color="0.6", ls=":", lw=0.8, label=f"exact periodic {self.upper:.4g}")
        ax.set(xlabel="hold length delta", ylabel="verified margin", title="certified hold limit: the search")
        ax.legend(fontsize=7)
        return ax


def _new_axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
    return ax


@dataclass(frozen=True, repr=False)
class LyapunovBound(Result):
    """Props. 1, 3 and 5: a Lyapunov hold bound and its parts.

    ``delta = c' (sigma_min(Q) - 5 sigma_max(Bd P + P Bd^T) d_v) / den - c'' D_v Sigma``
    with ``den = sigma_max(P) (sigma_max(A) + sigma_max(A1))**2``, clipped at 0;
    ``d_v = Sigma = 0`` gives Prop. 1. ``sigma_max_BdP`` is ``nan`` when no
    magnitude error was asked for.
    """

    delta: float
    sigma_min_Q: float
    sigma_max_P: float
    sigma_max_A: float
    sigma_max_A1: float
    c_prime: float
    form: LyapunovForm
    P: NDArray[np.float64]
    Q: NDArray[np.float64]
    sigma_max_BdP: float = math.nan
    d_v: float = 0.0
    reaction_delay: float = 0.0
    D_v: float = 0.0
    c_second: float = 0.0

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "form", LyapunovForm(self.form))
        except ValueError:
            raise InvalidValueError(f"form must be 'paper' or 'transposed'; got {self.form!r}") from None
        for name in ("P", "Q"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.ESTIMATED``: a trend up to the unknown constant c', not a certificate."""
        return AnswerKind.ESTIMATED

    def summary(self) -> str:
        """The bound with its constants and its parts, in a few lines.

        Returns
        -------
        str
        """
        which = "Prop. 1"
        if self.d_v:
            which = f"Prop. 3 (vanishing error d_v = {self.d_v:g})"
        if self.reaction_delay:
            which = f"Prop. 5 (reaction delay {self.reaction_delay:g}, D_v = {self.D_v:g})"
        return "\n".join([
            f"LyapunovBound ({which}, c' = {self.c_prime:g}): delta = {self.delta:.4g}, a trend up to the "
            "unknown constant c', not a certificate",
            f"  sigma_min(Q) = {self.sigma_min_Q:.4g}, sigma_max(P) = {self.sigma_max_P:.4g}, "
            f"sigma_max(A) = {self.sigma_max_A:.4g}, sigma_max(A1) = {self.sigma_max_A1:.4g}"])


@dataclass(frozen=True, repr=False)
class UltimateBound(Result):
    """Prop. 3, non-vanishing error: ``||x|| <= 10 d sigma_max(Bd P + P Bd^T) d_nv / sigma_min(Q)``.

    It holds for holds up to ``hold_bound.delta`` (Prop. 1's bound), "for some
    d > 1" (the decrease factor of the proof; 2 in Clarke's analysis).
    """

    bound: float
    d_nv: float
    d: float
    sigma_max_BdP: float
    hold_bound: LyapunovBound

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.ESTIMATED``: it rests on Prop. 1's bound, a trend."""
        return AnswerKind.ESTIMATED

    def summary(self) -> str:
        """The ultimate bound and the holds it holds for, in a few lines.

        Returns
        -------
        str
        """
        return (f"UltimateBound (Prop. 3, d_nv = {self.d_nv:g}, d = {self.d:g}): ||x|| <= {self.bound:.4g} "
                f"eventually\n  for holds up to Prop. 1's {self.hold_bound.delta:.4g} (c' = "
                f"{self.hold_bound.c_prime:g}); sigma_max(Bd P + P Bd^T) = {self.sigma_max_BdP:.4g}")


@dataclass(frozen=True, repr=False)
class StabilityMap(Result):
    """Spectral radius of the lifted map over a grid of periodic hold lengths.

    ``intervals`` lists every maximal stable interval ``(lo, hi)`` found on
    the grid, with endpoints refined by bisection where they lie inside it.
    """

    hs: NDArray[np.float64]
    radii: NDArray[np.float64]
    intervals: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        for name in ("hs", "radii"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def stable(self) -> NDArray[np.bool_]:
        return self.radii < 1.0

    @property
    def kind(self) -> AnswerKind:
        """``AnswerKind.EXACT``: the spectral radius of the lifted map at every grid point."""
        return AnswerKind.EXACT

    def summary(self) -> str:
        """The grid, the stable intervals and the smallest spectral radius, in a few lines.

        Returns
        -------
        str
        """
        if self.hs.size == 0:
            return "StabilityMap: no holds"
        i = int(np.argmin(self.radii))
        spans = ", ".join(f"({lo:.4g}, {hi:.4g})" for lo, hi in self.intervals) or "none"
        return (f"StabilityMap: {self.hs.size} periodic holds in [{self.hs[0]:.4g}, {self.hs[-1]:.4g}]\n"
                f"  stable intervals: {spans}\n"
                f"  smallest spectral radius {self.radii[i]:.4g} at hold {self.hs[i]:.4g}")

    def plot(self, ax=None):
        """The spectral radius against the hold, with ``rho = 1`` and the stable intervals shaded.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there instead of a new figure.

        Returns
        -------
        matplotlib Axes
        """
        ax = _new_axes(ax)
        ax.plot(self.hs, self.radii, color="tab:blue", lw=1.2, label="spectral radius of the lifted map")
        ax.axhline(1.0, color="0.3", ls="--", lw=0.8, label="rho = 1")
        for k, (lo, hi) in enumerate(self.intervals):
            ax.axvspan(lo, hi, color="tab:green", alpha=0.12, label="stable" if k == 0 else None)
        ax.set(xlabel="periodic hold h", ylabel="rho(Phi(h))", title="stability map", yscale="log")
        ax.legend(fontsize=7)
        return ax


class PeriodicHoldLimit(float):
    """Exact periodic hold limit: a float (seconds) that carries the reason for its value.

    Use it as a number; ``reason`` (a :class:`LimitReason`) says whether it is
    a crossing of ``rho = 1``, 0 for a reason, or only a lower bound because the
    scan stopped at ``h_max`` (``bounded`` is then True). Immutable.

    Parameters
    ----------
    delta : float
        The value (seconds).
    reason : LimitReason
    detail : str
        The reason in words, with the numbers of this case.
    h_max, step : float
        The scan's range and step.

    Attributes
    ----------
    delta : float
        The value as a plain float.
    reason, detail, h_max, step
        As given.
    """

    __slots__ = ("reason", "detail", "h_max", "step")
    reason: LimitReason
    detail: str
    h_max: float
    step: float

    def __new__(cls, delta: float, reason: LimitReason, detail: str, h_max: float, step: float):
        if not isinstance(reason, LimitReason):
            raise InvalidTypeError(f"reason must be a LimitReason; got {reason!r}")
        obj = super().__new__(cls, delta)
        for name, value in (("reason", reason), ("detail", detail), ("h_max", float(h_max)), ("step", float(step))):
            object.__setattr__(obj, name, value)
        return obj

    def __setattr__(self, name, value):
        raise AttributeError(f"PeriodicHoldLimit is immutable; cannot set {name!r}")

    def __reduce__(self):
        return (PeriodicHoldLimit, (float(self), self.reason, self.detail, self.h_max, self.step))

    @property
    def delta(self) -> float:
        return float(self)

    @property
    def bounded(self) -> bool:
        """True when the value is only a lower bound (no crossing up to ``h_max``)."""
        return self.reason is LimitReason.SCAN_CAP

    @property
    def kind(self) -> AnswerKind:
        """``EXACT`` (the lifted spectral radius), ``BOUNDED`` when only a lower bound (``bounded``)."""
        return AnswerKind.BOUNDED if self.bounded else AnswerKind.EXACT

    def __repr__(self) -> str:
        return f"PeriodicHoldLimit({float(self)!r}, {self.reason.name})"

    def __str__(self) -> str:
        return float.__repr__(self)
