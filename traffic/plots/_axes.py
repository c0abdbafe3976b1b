"""Axes helpers the figure modules share."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

__all__ = ["figure_axes", "log_ticks", "plain_log", "finite", "figure_legend", "plot_seen"]


def figure_axes(ax):
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def log_ticks(ax, xs) -> None:
    """A logarithmic x axis labelled at the data's values, at least a factor 3 apart (no crowding)."""
    ax.set_xscale("log")
    marks: list[float] = []
    for x in sorted(v for v in xs if v > 0):
        if not marks or x >= 3 * marks[-1]:
            marks.append(x)
    ax.set_xticks(marks, [f"{x:g}" for x in marks])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def plain_log(axis) -> None:
    """A logarithmic axis labelled in plain numbers, the minor ticks too where fewer than two powers of ten show.

    Call it after the data are drawn (it reads the axis's range). There
    matplotlib's default labels one tick, or writes 5x10^0.
    """
    lo, hi = sorted(axis.get_view_interval())
    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:.3g}"))
    decades = np.floor(np.log10(hi)) - np.ceil(np.log10(lo)) + 1 if lo > 0 else 2
    if decades >= 2:  # two powers of ten in view say the scale
        axis.set_minor_formatter(NullFormatter())
        return
    # fewer: label the minor ticks in view too, every k-th so that at most three carry a label
    ticks = [t for t in LogLocator(subs=[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]).tick_values(lo, hi) if lo <= t <= hi]
    step = max(1, -(-len(ticks) // 3))
    shown = {round(t, 12) for t in ticks[::step]}
    axis.set_minor_formatter(FuncFormatter(lambda value, _: f"{value:.2g}" if round(value, 12) in shown else ""))


def finite(values) -> np.ndarray:
    """Infinite limits (no loss of stability found) are left out of a line, not drawn at the edge."""
    v = np.asarray(values, dtype=float)
    return np.where(np.isfinite(v), v, np.nan)


def figure_legend(fig, axes) -> None:
    """One legend for the figure, below its panels, with every entry once."""
    entries: dict = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    # as many columns as fit the figure's width (about 2.3 inches an entry)
    ncol = max(1, min(len(entries), int(fig.get_figwidth() / 2.3)))
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=ncol, fontsize=7,
               frameon=False)


def plot_seen(ax, x, values, marker, colour, label, none):
    """Markers where the simulator found the boundary; a legend entry saying so where it found none."""
    v = finite(values)
    if np.any(np.isfinite(v)):
        ax.plot(x, v, marker, ms=7 if marker == "x" else 9, color=colour, label=label)
    else:
        ax.plot([], [], marker, ms=7, color="none", label=none)
