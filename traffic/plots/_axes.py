"""Axes helpers the figure modules share."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import LogFormatter, NullFormatter, NullLocator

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
    """A logarithmic axis labelled in plain numbers, minor ticks too where the range is short.

    Within a decade matplotlib's default labels one tick, or writes 5x10^0;
    the log formatter still chooses which ticks get a label (no crowding).
    """
    axis.set_major_formatter(LogFormatter())
    axis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(1.5, 0.6)))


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
