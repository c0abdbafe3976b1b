"""Figures of single simulations, sweeps and the simulated hold search: they draw results and compute nothing."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from ._axes import figure_axes, finite, log_ticks
from ..verdict import Verdict

if TYPE_CHECKING:  # plots draw results: the results import plots, not the reverse
    from ..simulate import Simulation

__all__ = ["time_space", "time_velocity", "sweep", "search_figure"]


def time_space(sim: Simulation, length: float | None, *, trajectory: int = 0, title: str | None = None, ax=None):
    """Time-space diagram coloured by velocity (the paper's Figs. 2a, 3a, 3c).

    Parameters
    ----------
    sim : Simulation
        With recorded trajectories.
    length : float or None
        Ring circumference (m): positions are drawn modulo it; None on the
        open road, drawn in the frame that moves at the equilibrium velocity.
    trajectory : int, optional
        Which simulated trajectory.
    title : str, optional
    ax : matplotlib Axes, optional
        Draw there instead of a new figure.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(ax)
    t = sim.times
    if length is None:
        pos = sim.positions[trajectory] - sim.equilibrium[1] * t[:, None]
    else:
        pos = np.mod(sim.positions[trajectory], length)
    vel = sim.velocities[trajectory]
    n = pos.shape[1]
    lo, hi = _span(vel)
    end = _transient_end(sim, trajectory)
    # about 400 instants in view, however finely the run was recorded: dots, not a smear
    every = max(1, int(np.searchsorted(t, end)) // 400)
    t, pos, vel = t[::every], pos[::every], vel[::every]
    pts = ax.scatter(np.repeat(t, n), pos.ravel(), c=vel.ravel(), s=1.0, cmap="viridis", vmin=lo, vmax=hi)
    where = "position - v* t (m)" if length is None else "position on the ring (m)"
    ax.set(xlabel="time (s)", ylabel=where, title=title or _title(sim, trajectory))
    ax.set_xlim(0, end)
    fig.colorbar(pts, ax=ax, label="velocity (m/s)")
    return fig, ax


def _title(sim: Simulation, trajectory: int) -> str:
    head = f"hold {sim.hold:.2f} s" if sim.controlled else "uncontrolled"
    recorded = np.flatnonzero(np.isfinite(sim.velocities[trajectory]).any(axis=1))
    if sim.collided[trajectory] and recorded.size:
        return f"{head}: collided at {sim.times[recorded[-1]]:.1f} s"
    return head


def _span(values) -> tuple[float, float]:
    """The colour scale of the data itself (a small dip must show), padded when it is flat."""
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = 0.05 * (hi - lo) or 0.5
    return lo - pad, hi + pad


def _transient_end(sim: Simulation, trajectory: int) -> float:
    """Where the motion has died down (the whole horizon if it never does): the time axis fits the transient."""
    v_star = sim.equilibrium[1]
    vel = sim.velocities[trajectory]
    recorded = np.isfinite(vel).any(axis=1)  # a collided run stops: nothing is recorded after it
    if not recorded.any():
        return float(sim.times[-1])
    last = float(sim.times[np.flatnonzero(recorded)[-1]])
    dev = np.zeros(len(sim.times))
    dev[recorded] = np.nanmax(np.abs(vel[recorded] - v_star), axis=1)
    if sim.head_velocity is not None and sim.head_velocity.size == dev.size:
        dev = np.maximum(dev, np.nan_to_num(np.abs(sim.head_velocity - v_star)))
    if not recorded[-1]:
        return last  # the run ended at the collision: show it all
    active = np.flatnonzero(dev > 0.02 * dev.max()) if dev.max() > 0 else np.zeros(0, int)
    end = sim.times[active[-1]] if active.size else sim.times[-1]
    return float(min(sim.times[-1], max(1.2 * end, 0.1 * sim.times[-1])))


def time_velocity(sim: Simulation, *, trajectory: int = 0, guided: int | Sequence[int] | None = 1,
                  title: str | None = None, ax=None):
    """Velocity of every vehicle over time, the guided ones in red (Figs. 2b, 3b, 3d).

    Parameters
    ----------
    sim : Simulation
        With recorded trajectories.
    trajectory : int, optional
        Which simulated trajectory.
    guided : int, sequence of int or None, optional
        The guided vehicles (1..n), drawn in red; None: no guided vehicle.
        An open road's head vehicle is drawn in black.
    title : str, optional
    ax : matplotlib Axes, optional
        Draw there instead of a new figure.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(ax)
    vel = sim.velocities[trajectory]
    ax.plot(sim.times, vel, color="0.6", lw=0.6)
    if sim.head_velocity is not None:
        ax.plot(sim.times, sim.head_velocity, color="black", lw=1.0, label="head")
    ax.set_xlim(0, _transient_end(sim, trajectory))
    marked = () if guided is None else (guided,) if isinstance(guided, (int, np.integer)) else tuple(guided)
    for i, g in enumerate(marked):
        label = f"vehicle {g} (guided)" if len(marked) == 1 else "guided vehicles" if i == 0 else None
        ax.plot(sim.times, vel[:, g - 1], color="red", lw=1.0, label=label)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.set(xlabel="time (s)", ylabel="velocity (m/s)", title=title or _title(sim, trajectory))
    return fig, ax


def sweep(rows, x: str, ys: tuple[str, ...], *, labels: tuple[str, ...] | None = None, ax=None, logx: bool = False):
    """Fields `ys` of study rows against field `x` (Figs. 4 and 8, Table III).

    Parameters
    ----------
    rows : sequence of dataclass rows
    x : str
        Field on the horizontal axis.
    ys : tuple of str
        Fields drawn (infinite values left out).
    labels : tuple of str, optional
        Legend entries (the field names by default).
    ax : matplotlib Axes, optional
    logx : bool, optional
        Logarithmic horizontal axis.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(ax)
    xs = [getattr(r, x) for r in rows]
    for i, y in enumerate(ys):
        ax.plot(xs, finite([getattr(r, y) for r in rows]), marker="o", label=labels[i] if labels else y)
    if logx:
        log_ticks(ax, xs)
    ax.set(xlabel=x)
    ax.legend()
    return fig, ax


def search_figure(limit, ax=None):
    """A simulated hold-limit search: each probed hold and its verdict.

    Parameters
    ----------
    limit : SimulationHoldLimit
    ax : matplotlib Axes, optional
        Draw there instead of a new figure.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(ax)
    rows = {v: i for i, v in enumerate(Verdict)}
    for verdict, marker, color in ((Verdict.CONVERGED, "o", "tab:green"), (Verdict.INCONCLUSIVE, "s", "tab:orange"),
                                   (Verdict.DIVERGING, "x", "tab:red")):
        hs = [p.hold for p in limit.probes if p.verdict is verdict]
        ax.plot(hs, [rows[verdict]] * len(hs), marker, color=color, ls="none", label=verdict.label)
    ax.axvline(limit.delta, color="0.3", ls="--", lw=0.8, label=f"limit {limit.delta:.2f} s")
    ax.set_yticks(list(rows.values()), [v.label for v in rows])
    ax.set_ylim(-0.5, len(rows) - 0.5)
    ax.set(xlabel="hold (s)", ylabel="verdict", title="simulated holds of the search")
    ax.legend(fontsize=7, loc="best")
    return fig, ax
