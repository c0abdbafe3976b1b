"""The paper's figures (Figs. 4-8 and their companions): they draw study tables and compute nothing."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ._axes import figure_axes, figure_legend, finite, log_ticks, plain_log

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
    """Fig. 4: one column per parameter of the sensitivity rows, each quantity on its own axis.

    Top the hold limits in seconds (simulation, exact periodic, LK); below the
    Lyapunov bound (s, logarithmic: it lies orders of magnitude lower) and the
    OVM criterion (1/s). The paper draws the last two rescaled onto the limits'
    axis; on one axis unlike scales look like agreement, so each has its own.

    Parameters
    ----------
    rows : sequence of SensitivityRow

    Returns
    -------
    (fig, axes)
        ``axes`` of shape (3 * groups, columns): rows of limits, bounds and
        criteria for each group of up to five parameters.
    """
    params = list(dict.fromkeys(r.parameter for r in rows))
    cols = min(5, len(params))
    groups = -(-len(params) // cols)
    fig, axes = plt.subplots(3 * groups, cols, figsize=(3.2 * cols, 6.3 * groups + 0.6), constrained_layout=True,
                             squeeze=False, height_ratios=[1.4, 1.0, 1.0] * groups)
    for k in range(len(params), groups * cols):
        for a in axes[3 * (k // cols):3 * (k // cols) + 3, k % cols]:
            a.set_visible(False)
    for k, name in enumerate(params):
        top, mid, low = axes[3 * (k // cols):3 * (k // cols) + 3, k % cols]
        mine = sorted((r for r in rows if r.parameter == name), key=lambda r: r.value)
        xs = [r.value for r in mine]
        for field, label, style in (("simulation", "simulation", "-o"), ("exact", "exact periodic", "--^"),
                                    ("lk", "Lyapunov-Krasovskii", "-.s")):
            top.plot(xs, finite([getattr(r, field) for r in mine]), style, ms=3, label=label)
        mid.plot(xs, finite([r.lyapunov for r in mine]), ":x", ms=3, color="0.45", label="Lyapunov bound (Prop. 1)")
        low.plot(xs, [r.string_stability for r in mine], ":+", ms=3, color="tab:purple",
                 label="OVM criterion alpha + 2 beta - 2 V'(s)")
        low.axhline(0.0, color="0.7", lw=0.6)
        for a in (top, mid, low):
            if name in ("k_mult", "gamma_s"):
                log_ticks(a, xs)
            if name == "joint":
                a.set_xticks(xs)
        mid.set_yscale("log")
        plain_log(mid.yaxis)
        top.set(ylabel="hold limit (s)", title=f"varying {name}")
        mid.set(ylabel="bound (s)", title="Prop. 1 bound (c' = 1)")
        low.set(xlabel=_PARAMETER_LABELS.get(name, name), ylabel="criterion (1/s)", title="OVM criterion")
    figure_legend(fig, axes.flat)
    return fig, axes


def human_error_figure(magnitude, vanishing, delay):
    """Fig. 8: simulated quantities above, the matching theory below, one column per error.

    The theory (Props. 3 and 5 with ``c' = c'' = 1``) lies orders of magnitude
    from the simulation, so it has its own panel and axis: drawn on a second
    axis over the simulation, unlike scales would look like agreement.

    Parameters
    ----------
    magnitude, vanishing, delay : sequence of ErrorRow
        Ultimate bound versus ``d_nv``, hold limit versus ``d_v``, hold limit
        versus reaction delay (with the exact delayed limit and the LK
        certificate when the rows have them).

    Returns
    -------
    (fig, axes)
        ``axes[0]`` the simulations, ``axes[1]`` the theory, shape (2, 3).
    """
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.6), sharex="col", constrained_layout=True)
    panels = ((magnitude, "non-vanishing error d_nv (m/s^2)", "ultimate bound ||x|| (m, m/s)", "Prop. 3 bound",
               "non-vanishing magnitude error"),
              (vanishing, "vanishing error d_v (1/s^2)", "simulation hold limit (s)", "Prop. 3 hold bound (s)",
               "vanishing magnitude error"),
              (delay, "reaction delay Sigma (s)", "hold limit (s)", "Prop. 5 hold bound (s)", "reaction delay"))
    for top, low, (rows, xlabel, ylabel, theory, title) in zip(axes[0], axes[1], panels):
        xs = [r.level for r in rows]
        top.plot(xs, [r.simulated for r in rows], marker="o", label="simulation")
        if any(np.isfinite(r.exact) for r in rows):
            top.plot(xs, finite([r.exact for r in rows]), marker="^", ls="--", label="exact periodic")
        if any(np.isfinite(r.lk) for r in rows):
            top.plot(xs, finite([r.lk for r in rows]), marker="s", ls="-.", label="LK certificate")
        top.set(ylabel=ylabel, title=f"{title}: simulation")
        top.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize=7, frameon=False)
        low.plot(xs, [r.theory for r in rows], color="0.4", ls=":", marker="x")
        low.set(xlabel=xlabel, ylabel=theory, title=f"{title}: theory (c' = 1)")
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
    plain_log(a2.yaxis)
    figure_legend(fig, (a1, a2))
    return fig, (a1, a2)


def lyapunov_parts_figure(rows):
    """Fig. 5: the denominator parts of Prop. 1 above, its bound below, along each parameter.

    Parameters
    ----------
    rows : sequence of LyapunovPartsRow

    Returns
    -------
    (fig, axes)
        One column per parameter: ``axes[0]`` the singular values, ``axes[1]``
        the bound (s), each on its own axis.
    """
    params = list(dict.fromkeys(r.parameter for r in rows))
    fig, axes = plt.subplots(2, len(params), figsize=(3.4 * len(params), 5.4), sharex="col",
                             constrained_layout=True, squeeze=False)
    for ax, low, name in zip(axes[0], axes[1], params):
        mine = sorted((r for r in rows if r.parameter == name), key=lambda r: r.value)
        xs = [r.value for r in mine]
        for field, label, style, color in (("sigma_max_P", "sigma_max(P)", "--", "tab:green"),
                                           ("sigma_max_A", "sigma_max(A)", ":", "tab:red"),
                                           ("sigma_max_A1", "sigma_max(A1)", "-.", "tab:orange")):
            ax.plot(xs, [getattr(r, field) for r in mine], style, color=color, label=label)
        ax.set(ylabel="singular value", yscale="log", title=f"varying {name}: parts")
        plain_log(ax.yaxis)
        low.plot(xs, [r.bound for r in mine], "b-", label="Lyapunov bound (s)")
        low.set(xlabel=_PARAMETER_LABELS.get(name, name), ylabel="bound (s)", title=f"varying {name}: bound")
    figure_legend(fig, [*axes[0], *axes[1]])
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
