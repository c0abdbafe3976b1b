"""Figures of simulations: they draw results and compute nothing."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .simulate import Simulation  # noqa: E402

__all__ = ["time_space", "time_velocity", "sweep"]


def time_space(sim: Simulation, length: float, *, trajectory: int = 0, title: str | None = None, ax=None):
    """Time-space diagram coloured by velocity (the paper's Figs. 2a, 3a, 3c).

    Returns
    -------
    (fig, ax)
    """
    fig, ax = _axes(ax)
    t = sim.times
    pos = np.mod(sim.positions[trajectory], length)
    vel = sim.velocities[trajectory]
    n = pos.shape[1]
    pts = ax.scatter(np.repeat(t, n), pos.ravel(), c=vel.ravel(), s=1.0, cmap="viridis", vmin=0)
    ax.set(xlabel="time (s)", ylabel="position on the ring (m)", title=title or f"hold {sim.hold:.2f} s")
    fig.colorbar(pts, ax=ax, label="velocity (m/s)")
    return fig, ax


def time_velocity(sim: Simulation, *, trajectory: int = 0, guided: bool = True, title: str | None = None, ax=None):
    """Velocity of every vehicle over time, the guided one in red (Figs. 2b, 3b, 3d).

    Returns
    -------
    (fig, ax)
    """
    fig, ax = _axes(ax)
    vel = sim.velocities[trajectory]
    ax.plot(sim.times, vel[:, 1:], color="0.6", lw=0.6)
    ax.plot(sim.times, vel[:, 0], color="red" if guided else "0.6", lw=1.0, label="vehicle 1")
    ax.set(xlabel="time (s)", ylabel="velocity (m/s)", title=title or f"hold {sim.hold:.2f} s")
    return fig, ax


def _axes(ax):
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def sweep(rows, x: str, ys: tuple[str, ...], *, labels: tuple[str, ...] | None = None, ax=None, logx: bool = False):
    """Fields `ys` of study rows against field `x` (Figs. 4 and 8, Table III).

    Returns
    -------
    (fig, ax)
    """
    fig, ax = _axes(ax)
    xs = [getattr(r, x) for r in rows]
    for i, y in enumerate(ys):
        ax.plot(xs, [getattr(r, y) for r in rows], marker="o", label=labels[i] if labels else y)
    if logx:
        ax.set_xscale("log")
    ax.set(xlabel=x)
    ax.legend()
    return fig, ax
