"""The paper's figures (Figs. 4-8 and their companions): they draw study tables and compute nothing."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

from ._axes import figure_axes, figure_legend, finite, log_ticks

__all__ = ["design_figure", "sensitivity_figure", "human_error_figure", "wave_figure", "lyapunov_parts_figure",
           "ov_function_figure", "gain_profile_figure"]

#: Axis labels, with units, of the parameters the studies vary.
_PARAMETER_LABELS = {
    "length": "ring length L (m)", "n": "vehicles n", "s_st": "s_st (m)", "s_go": "s_go (m)",
    "v_max": "v_max (m/s)", "alpha": "alpha (1/s)", "beta": "beta (1/s)", "k_mult": "k_mult (gain factor)",
    "gamma_s": "gamma_s (1/m)", "gamma_v": "gamma_v (s/m)", "joint": "joint scenario",
}


def design_figure(rows, reference: dict[float, float] | None = None):
    """Table III as a figure: simulation and exact hold limits of Cor. 1 designs against ``delta_in``.

    Parameters
    ----------
    rows : sequence of DesignRow
    reference : dict of float to float, optional
        Simulation hold limits reported elsewhere (the paper's row) by
        ``delta_in``; each is drawn at its own ``delta_in``, those of
        ``delta_in`` values the rows lack are left out.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(None)
    for objective in dict.fromkeys(r.objective for r in rows):
        mine = sorted((r for r in rows if r.objective == objective), key=lambda r: r.delta_in)
        line, = ax.plot([r.delta_in for r in mine], [r.simulation for r in mine], marker="o",
                        label=f"{objective}: simulation")
        ax.plot([r.delta_in for r in mine], finite([r.exact for r in mine]), ls="--", color=line.get_color(),
                label=f"{objective}: exact periodic")
    deltas = sorted({r.delta_in for r in rows})
    if reference is not None:
        mine = [d for d in deltas if d in reference]
        ax.plot(mine, [reference[d] for d in mine], marker="s", ls="none", color="k", label="paper: simulation")
    ax.plot(deltas, deltas, color="0.7", lw=0.8, label="hold = design hold")
    ax.set(xlabel="design hold Delta_in (s)", ylabel="hold limit (s)", yscale="log",
           title="Table III: Cor. 1 designs")
    ax.legend(fontsize=7)
    return fig, ax


def sensitivity_figure(rows):
    """Fig. 4: one panel per parameter of the sensitivity rows.

    Simulation, exact periodic and LK limits are in seconds; the Lyapunov bound
    and the OVM criterion, on other scales, are drawn min-max rescaled onto each
    panel as in the paper (their scales are Table II: ``studies.table_ii``).

    Parameters
    ----------
    rows : sequence of SensitivityRow

    Returns
    -------
    (fig, axes)
    """
    params = list(dict.fromkeys(r.parameter for r in rows))
    cols = min(5, len(params))
    nrows = -(-len(params) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.8 * nrows + 0.6), constrained_layout=True,
                             squeeze=False)
    for ax in axes.flat[len(params):]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, params):
        mine = sorted((r for r in rows if r.parameter == name), key=lambda r: r.value)
        xs = [r.value for r in mine]
        top = 0.0
        for field, label, style in (("simulation", "simulation", "-o"), ("exact", "exact periodic", "--^"),
                                    ("lk", "Lyapunov-Krasovskii", "-.s")):
            ys = finite([getattr(r, field) for r in mine])
            ax.plot(xs, ys, style, ms=3, label=label)
            top = max(top, float(np.nanmax(ys)) if np.any(np.isfinite(ys)) else 0.0)
        for field, label, style in (("lyapunov", "Lyapunov (rescaled)", ":x"),
                                    ("string_stability", "OVM criterion (rescaled)", ":+")):
            ys = np.array([getattr(r, field) for r in mine], dtype=float)
            span = np.ptp(ys)
            if span > 0:  # a constant (the OVM criterion under control parameters) says nothing here
                ax.plot(xs, (ys - ys.min()) / span * top, style, ms=3,
                        color="0.45" if field == "lyapunov" else "tab:purple", label=label)
        if name in ("k_mult", "gamma_s"):
            log_ticks(ax, xs)
        if name == "joint":
            ax.set_xticks(xs)
        ax.set(xlabel=_PARAMETER_LABELS.get(name, name), ylabel="hold limit (s)", title=f"varying {name}")
    figure_legend(fig, axes.flat)
    return fig, axes


def human_error_figure(magnitude, vanishing, delay):
    """Fig. 8: simulated quantities beside the matching theory, one panel per error.

    Parameters
    ----------
    magnitude, vanishing, delay : sequence of ErrorRow
        Ultimate bound versus ``d_nv``, hold limit versus ``d_v``, hold limit
        versus reaction delay (with the exact delayed limit and the LK
        certificate when the rows have them).

    Returns
    -------
    (fig, axes)
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    panels = ((magnitude, "non-vanishing error d_nv (m/s^2)", "ultimate bound ||x|| (m, m/s)", "Prop. 3 bound",
               "non-vanishing magnitude error"),
              (vanishing, "vanishing error d_v (1/s^2)", "simulation hold limit (s)", "Prop. 3 hold bound (s)",
               "vanishing magnitude error"),
              (delay, "reaction delay Sigma (s)", "hold limit (s)", "Prop. 5 hold bound (s)", "reaction delay"))
    for ax, (rows, xlabel, ylabel, theory, title) in zip(axes, panels):
        xs = [r.level for r in rows]
        ax.plot(xs, [r.simulated for r in rows], marker="o", label="simulation")
        if any(np.isfinite(r.exact) for r in rows):
            ax.plot(xs, finite([r.exact for r in rows]), marker="^", ls="--", label="exact periodic")
        if any(np.isfinite(r.lk) for r in rows):
            ax.plot(xs, finite([r.lk for r in rows]), marker="s", ls="-.", label="LK certificate")
        right = ax.twinx()
        right.plot(xs, [r.theory for r in rows], color="0.4", ls=":", marker="x", label=theory)
        right.set_ylabel(theory)
        ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
        handles, labels = ax.get_legend_handles_labels()
        more, names = right.get_legend_handles_labels()
        ax.legend(handles + more, labels + names, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2,
                  fontsize=7, frameon=False)
    return fig, axes


def wave_figure(rows):
    """The open road's wave study: amplification at the tail versus hold, per guided position.

    Parameters
    ----------
    rows : sequence of WaveRow
        From :func:`traffic.waves.wave_study` (position 0: the uncontrolled platoon).

    Returns
    -------
    (fig, axes)
        Left the peak ratio, right the L2 ratio with Prop. 4's certified level.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    free = [r for r in rows if r.position == 0]
    for p in dict.fromkeys(r.position for r in rows if r.position):
        mine = sorted((r for r in rows if r.position == p), key=lambda r: r.hold)
        hs = [r.hold for r in mine]
        line, = a1.plot(hs, finite([r.peak for r in mine]), "-o", ms=3, label=f"guided vehicle {p}")
        a2.plot(hs, finite([r.l2 for r in mine]), "-o", ms=3, color=line.get_color(), label=f"guided vehicle {p}")
        a2.plot(hs, finite([r.level for r in mine]), "--", color=line.get_color(), lw=0.8,
                label=f"Prop. 4 level, vehicle {p}")
    for ax, field in ((a1, "peak"), (a2, "l2")):
        for r in free:
            ax.axhline(getattr(r, field), color="0.3", ls=":", label="uncontrolled")
        ax.axhline(1.0, color="0.7", lw=0.6)
        ax.set(xlabel="hold (s)")
    a1.set(ylabel="peak |v_n - v*| / peak |v_0 - v*|", title="peak amplification at the tail")
    a2.set(ylabel="||v_n - v*||_2 / ||v_0 - v*||_2", yscale="log", title="L2 amplification at the tail")
    a2.yaxis.set_minor_formatter(NullFormatter())
    figure_legend(fig, (a1, a2))
    return fig, (a1, a2)


def lyapunov_parts_figure(rows):
    """Fig. 5: the denominator parts of Prop. 1 and its bound along each parameter.

    Parameters
    ----------
    rows : sequence of LyapunovPartsRow

    Returns
    -------
    (fig, axes)
        One panel per parameter; the bound on the right axis.
    """
    params = list(dict.fromkeys(r.parameter for r in rows))
    fig, axes = plt.subplots(1, len(params), figsize=(3.4 * len(params), 3.0), constrained_layout=True,
                             squeeze=False)
    twins = []
    for ax, name in zip(axes[0], params):
        mine = sorted((r for r in rows if r.parameter == name), key=lambda r: r.value)
        xs = [r.value for r in mine]
        for field, label, style, color in (("sigma_max_P", "sigma_max(P)", "--", "tab:green"),
                                           ("sigma_max_A", "sigma_max(A)", ":", "tab:red"),
                                           ("sigma_max_A1", "sigma_max(A1)", "-.", "tab:orange")):
            ax.plot(xs, [getattr(r, field) for r in mine], style, color=color, label=label)
        twin = ax.twinx()
        twins.append(twin)
        twin.plot(xs, [r.bound for r in mine], "b-", label="Lyapunov bound (s)")
        twin.set_ylabel("bound (s)", color="b")
        ax.set(xlabel=_PARAMETER_LABELS.get(name, name), ylabel="singular value", yscale="log",
               title=f"varying {name}")
        ax.yaxis.set_minor_formatter(NullFormatter())  # the minor labels of a short log axis crowd it
    figure_legend(fig, [*axes[0], *twins])
    return fig, axes


def ov_function_figure(s, v, equilibrium: tuple[float, float], steepest: tuple[float, float]):
    """Fig. 6: the optimal velocity function with the equilibrium and its steepest point.

    Parameters
    ----------
    s, v : array_like
        Spacings (m) and ``V(s)`` (m/s).
    equilibrium : (float, float)
        ``(s*, V(s*))``.
    steepest : (float, float)
        Where ``V`` is steepest.

    Returns
    -------
    (fig, ax)
    """
    fig, ax = figure_axes(None)
    ax.plot(s, v, color="tab:blue", label="V(s)")
    ax.plot(*steepest, "o", mfc="none", color="black", ms=9, label="steepest point")
    ax.plot(*equilibrium, "r*", ms=12, label="equilibrium (s*, v*)")
    ax.set(xlabel="spacing s (m)", ylabel="optimal velocity V(s) (m/s)", title="the optimal velocity function")
    ax.legend(fontsize=8)
    return fig, ax


def gain_profile_figure(gains: dict):
    """Fig. 7: each gain's weights on the spacing and on the velocity errors, vehicle by vehicle.

    Parameters
    ----------
    gains : dict of str to array_like, shape (1, 2n)
        Full-coordinate gains ``[s~1, v~1, ..., s~n, v~n]`` by name.

    Returns
    -------
    (fig, axes)
        Top row spacing weights, bottom row velocity weights; a column per gain.
    """
    fig, axes = plt.subplots(2, len(gains), figsize=(3.6 * len(gains), 4.4), constrained_layout=True,
                             squeeze=False)
    for j, (name, K) in enumerate(gains.items()):
        k = np.asarray(K, dtype=float).ravel()
        vehicles = np.arange(1, k.size // 2 + 1)
        for i, (part, label) in enumerate(((k[0::2], "weight on s~i (1/s^2)"), (k[1::2], "weight on v~i (1/s)"))):
            axes[i][j].bar(vehicles, part, color="tab:blue" if i == 0 else "tab:green")
            axes[i][j].set(xlabel="vehicle i", ylabel=label)
            axes[i][j].set_title(f"{name}: {('spacing', 'velocity')[i]} weights", fontsize=9)
    return fig, axes
