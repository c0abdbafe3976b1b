"""Figures of simulations: they draw results and compute nothing."""

from __future__ import annotations

from typing import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter, NullLocator

from .simulate import Simulation

__all__ = ["time_space", "time_velocity", "sweep", "search_figure",
           "design_figure", "sensitivity_figure", "human_error_figure",
           "design_front_figure", "hold_designs_figure", "wave_figure", "lyapunov_parts_figure", "ov_function_figure",
           "gain_profile_figure", "timing_figure", "penetration_figure", "drivers_figure", "safety_figure"]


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
    fig, ax = _axes(ax)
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
    ax.set(xlabel="time (s)", ylabel=where, title=title or _title(sim))
    ax.set_xlim(0, end)
    fig.colorbar(pts, ax=ax, label="velocity (m/s)")
    return fig, ax


def _title(sim: Simulation) -> str:
    return f"hold {sim.hold:.2f} s" if sim.controlled else "uncontrolled"


def _span(values) -> tuple[float, float]:
    """The colour scale of the data itself (a small dip must show), padded when it is flat."""
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = 0.05 * (hi - lo) or 0.5
    return lo - pad, hi + pad


def _transient_end(sim: Simulation, trajectory: int) -> float:
    """Where the motion has died down (the whole horizon if it never does): the time axis fits the transient."""
    v_star = sim.equilibrium[1]
    dev = np.nanmax(np.abs(sim.velocities[trajectory] - v_star), axis=1)
    if sim.head_velocity is not None and sim.head_velocity.size == dev.size:
        dev = np.maximum(dev, np.abs(sim.head_velocity - v_star))
    active = np.flatnonzero(dev > 0.02 * np.nanmax(dev)) if np.nanmax(dev) > 0 else np.zeros(0, int)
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
    fig, ax = _axes(ax)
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
    ax.set(xlabel="time (s)", ylabel="velocity (m/s)", title=title or _title(sim))
    return fig, ax


def _axes(ax):
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 3.5), constrained_layout=True)
        return fig, ax
    return ax.figure, ax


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
    fig, ax = _axes(ax)
    xs = [getattr(r, x) for r in rows]
    for i, y in enumerate(ys):
        ax.plot(xs, _finite([getattr(r, y) for r in rows]), marker="o", label=labels[i] if labels else y)
    if logx:
        _log_ticks(ax, xs)
    ax.set(xlabel=x)
    ax.legend()
    return fig, ax


def _log_ticks(ax, xs) -> None:
    """A logarithmic x axis labelled at the data's values, at least a factor 3 apart (no crowding)."""
    ax.set_xscale("log")
    marks: list[float] = []
    for x in sorted(v for v in xs if v > 0):
        if not marks or x >= 3 * marks[-1]:
            marks.append(x)
    ax.set_xticks(marks, [f"{x:g}" for x in marks])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _finite(values) -> np.ndarray:
    """Infinite limits (no loss of stability found) are left out of a line, not drawn at the edge."""
    v = np.asarray(values, dtype=float)
    return np.where(np.isfinite(v), v, np.nan)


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
    fig, ax = _axes(None)
    for objective in dict.fromkeys(r.objective for r in rows):
        mine = sorted((r for r in rows if r.objective == objective), key=lambda r: r.delta_in)
        line, = ax.plot([r.delta_in for r in mine], [r.simulation for r in mine], marker="o",
                        label=f"{objective}: simulation")
        ax.plot([r.delta_in for r in mine], _finite([r.exact for r in mine]), ls="--", color=line.get_color(),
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


#: Axis labels, with units, of the parameters the studies vary.
_PARAMETER_LABELS = {
    "length": "ring length L (m)", "n": "vehicles n", "s_st": "s_st (m)", "s_go": "s_go (m)",
    "v_max": "v_max (m/s)", "alpha": "alpha (1/s)", "beta": "beta (1/s)", "k_mult": "k_mult (gain factor)",
    "gamma_s": "gamma_s (1/m)", "gamma_v": "gamma_v (s/m)", "joint": "joint scenario",
}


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
            ys = _finite([getattr(r, field) for r in mine])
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
            _log_ticks(ax, xs)
        if name == "joint":
            ax.set_xticks(xs)
        ax.set(xlabel=_PARAMETER_LABELS.get(name, name), ylabel="hold limit (s)", title=f"varying {name}")
    _figure_legend(fig, axes.flat)
    return fig, axes


def _figure_legend(fig, axes) -> None:
    """One legend for the figure, below its panels, with every entry once."""
    entries: dict = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    # as many columns as fit the figure's width (about 2.3 inches an entry)
    ncol = max(1, min(len(entries), int(fig.get_figwidth() / 2.3)))
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=ncol, fontsize=7,
               frameon=False)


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
            ax.plot(xs, _finite([r.exact for r in rows]), marker="^", ls="--", label="exact periodic")
        if any(np.isfinite(r.lk) for r in rows):
            ax.plot(xs, _finite([r.lk for r in rows]), marker="s", ls="-.", label="LK certificate")
        right = ax.twinx()
        right.plot(xs, [r.theory for r in rows], color="0.4", ls=":", marker="x", label=theory)
        right.set_ylabel(theory)
        ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
        handles, labels = ax.get_legend_handles_labels()
        more, names = right.get_legend_handles_labels()
        ax.legend(handles + more, labels + names, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2,
                  fontsize=7, frameon=False)
    return fig, axes


def design_front_figure(rows, marks: dict[str, float] | None = None):
    """The front between cost and certified hold: held cost at the certified hold, one line per family.

    Parameters
    ----------
    rows : sequence of FrontRow
        From :func:`traffic.design.design_study`.
    marks : dict of str to float, optional
        Hold lengths drawn as vertical lines (the paper's best simulated designs).

    Returns
    -------
    (fig, ax)
    """
    fig, ax = _axes(None)
    for family in dict.fromkeys(r.family for r in rows):
        mine = sorted((r for r in rows if r.family == family and r.certified > 0 and np.isfinite(r.cost)),
                      key=lambda r: r.certified)
        ax.plot([r.certified for r in mine], [r.cost for r in mine], marker="o", label=family)
    for i, (label, hold) in enumerate((marks or {}).items()):
        ax.axvline(hold, color="0.5", linestyle=("--", ":")[i % 2], label=f"{label}: {hold} s (simulated)")
    ax.set_yscale("log")
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set(xlabel="certified hold (Prop. 2, s)", ylabel="held cost at that hold", title="cost against certified hold")
    ax.legend(fontsize=7)
    return fig, ax


def hold_designs_figure(rows):
    """Designs for a hold side by side: certified and simulated holds, and the cost of every hold pattern.

    Parameters
    ----------
    rows : sequence of HoldDesignRow
        From :func:`traffic.hold_designs.hold_designs`.

    Returns
    -------
    (fig, axes)
        Left the certified (lifted) and simulated hold limits against the hold
        designed for, right the guaranteed and the periodic held cost there.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    holds = sorted({r.hold for r in rows})
    a1.plot(holds, holds, color="0.7", lw=0.8, label="hold designed for")
    for family in dict.fromkeys(r.family for r in rows):
        mine = sorted((r for r in rows if r.family == family and r.designed), key=lambda r: r.hold)
        hs = [r.hold for r in mine]
        line, = a1.plot(hs, [r.certified for r in mine], "-o", ms=3, label=f"{family}: certified")
        if any(np.isfinite(r.simulation) for r in mine):
            a1.plot(hs, _finite([r.simulation for r in mine]), "--", color=line.get_color(), lw=0.8,
                    label=f"{family}: simulated")
        a2.plot(hs, _finite([r.guaranteed_cost for r in mine]), "-o", ms=3, color=line.get_color(),
                label=f"{family}: guaranteed")
        a2.plot(hs, _finite([r.cost for r in mine]), ":", color=line.get_color(), lw=0.8,
                label=f"{family}: held, periodic")
    a1.set(xlabel="hold designed for (s)", ylabel="hold limit (s)", title="certified (lifted) and simulated limits")
    a2.set(xlabel="hold designed for (s)", ylabel="cost (paper's H2 weights)", yscale="log",
           title="cost of every hold pattern up to the hold")
    a2.yaxis.set_minor_formatter(NullFormatter())
    _figure_legend(fig, (a1, a2))
    return fig, (a1, a2)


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
        line, = a1.plot(hs, _finite([r.peak for r in mine]), "-o", ms=3, label=f"guided vehicle {p}")
        a2.plot(hs, _finite([r.l2 for r in mine]), "-o", ms=3, color=line.get_color(), label=f"guided vehicle {p}")
        a2.plot(hs, _finite([r.level for r in mine]), "--", color=line.get_color(), lw=0.8,
                label=f"Prop. 4 level, vehicle {p}")
    for ax, field in ((a1, "peak"), (a2, "l2")):
        for r in free:
            ax.axhline(getattr(r, field), color="0.3", ls=":", label="uncontrolled")
        ax.axhline(1.0, color="0.7", lw=0.6)
        ax.set(xlabel="hold (s)")
    a1.set(ylabel="peak |v_n - v*| / peak |v_0 - v*|", title="peak amplification at the tail")
    a2.set(ylabel="||v_n - v*||_2 / ||v_0 - v*||_2", yscale="log", title="L2 amplification at the tail")
    a2.yaxis.set_minor_formatter(NullFormatter())
    _figure_legend(fig, (a1, a2))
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
    _figure_legend(fig, [*axes[0], *twins])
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
    fig, ax = _axes(None)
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
    from .simulate import Verdict

    fig, ax = _axes(ax)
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


def timing_figure(limits, points, jitter=()):
    """The ring under random holds: the stability regions in the plane of mean hold and spread, cost and runs.

    Parameters
    ----------
    limits : sequence of TimingLimitRow
    points : sequence of TimingRow
        From :func:`traffic.timing_study.timing_study`.
    jitter : sequence of JitterRow, optional
        From :func:`traffic.timing_study.jitter_study`: a fourth panel, ``J(L)``.

    Returns
    -------
    (fig, axes)
        Left the plane of mean hold and spread of uniform holds: certified for
        every pattern (the longest hold below the certified one), mean-square
        stable, unstable, the almost-sure limit (certified), with the share of
        converging simulations at each point; middle the expected cost; right
        the share of converging runs with the almost-sure limits, both against
        the mean hold, with the exponential family; with `jitter`, the jitter
        margin against the shortest delay.
    """
    lim = {(r.family, r.spread): r.limit for r in limits}
    sure = {(r.family, r.spread): getattr(r, "almost_sure", np.nan) for r in limits}
    certified, periodic = lim.get(("certified", 0.0), np.nan), lim.get(("periodic", 0.0), np.nan)
    spreads = sorted(w for f, w in lim if f == "uniform")
    fig, axes = plt.subplots(1, 4 if jitter else 3, figsize=(17 if jitter else 13, 4.0), constrained_layout=True)
    a1, a2, a3 = axes[:3]
    w = np.array([0.0, *spreads])
    ms = np.array([periodic, *[lim[("uniform", s)] for s in spreads]])  # spread 0: one hold, the periodic limit
    cert = certified * (1 - w / 2)  # the longest hold a = m / (1 - w / 2) at most the certified hold
    right = max(ms.max(), max((p.mean for p in points), default=0.0)) * 1.1
    a1.fill_betweenx(w, 0, cert, color="#cfe8cf", label="certified for every pattern")
    a1.fill_betweenx(w, cert, ms, color="#d6e4f5", label="mean-square stable")
    a1.fill_betweenx(w, ms, right, color="#f6d5d5", label="mean-square unstable")
    a1.plot(ms, w, "-", color="#3b6fb6", lw=1)
    a1.plot(cert, w, "-", color="#3d8b3d", lw=1)
    almost = np.array([periodic, *[sure[("uniform", s)] for s in spreads]])  # one hold: almost sure is periodic
    if np.any(np.isfinite(almost[1:])):
        a1.plot(almost, w, "-.", color="#7b3fa0", lw=1.4, label="almost-sure limit (certified)")
    uniform = [p for p in points if p.family == "uniform"]
    if uniform:
        sc = a1.scatter([p.mean for p in uniform], [p.spread for p in uniform],
                        c=[p.converged / p.runs for p in uniform], cmap="RdYlGn", vmin=0, vmax=1, s=28,
                        edgecolors="k", linewidths=0.4, zorder=3)
        fig.colorbar(sc, ax=a1, label="share of simulations converging", shrink=0.8)
    a1.set(xlim=(0, right), ylim=(0, 1.02), xlabel="mean hold (s)", ylabel="spread w (holds on [(1 - w) a, a])",
           title="uniform random holds")
    for family, spread, style in [("uniform", s, "-o") for s in spreads] + [("exponential", 0.0, "--s")]:
        mine = sorted((p for p in points if p.family == family and p.spread == spread), key=lambda p: p.mean)
        if not mine:
            continue
        label = f"uniform, w = {spread:g}" if family == "uniform" else "exponential"
        line, = a2.plot([p.mean for p in mine], _finite([p.cost for p in mine]), style, ms=3, label=label)
        a3.plot([p.mean for p in mine], [p.converged / p.runs for p in mine], style, ms=3, color=line.get_color(),
                label=label)
        a2.axvline(lim.get((family, spread), np.nan), color=line.get_color(), lw=0.6, ls=":")
        a3.axvline(sure.get((family, spread), np.nan), color=line.get_color(), lw=0.8, ls="-.")
    for ax in (a2, a3):
        ax.axvline(certified, color="#3d8b3d", lw=1.0, label="certified hold (every pattern)")
        ax.axvline(periodic, color="k", lw=0.8, ls="--", label="exact periodic limit")
        ax.set(xlabel="mean hold (s)", xlim=(0, right))
    a2.set(yscale="log", ylabel="expected cost (linearised loop)", title="expected cost (dotted: mean-square limits)")
    a3.set(ylim=(-0.03, 1.03), ylabel="share of simulations converging",
           title="nonlinear runs, random holds\n(dash-dot: almost-sure limits)")
    if jitter:
        a4 = axes[3]
        rows = sorted(jitter, key=lambda r: r.delay)
        Ls = [r.delay for r in rows]
        a4.plot(Ls, [r.upper for r in rows], "k--", label="exact bound (a constant delay L + J fails)")
        a4.plot(Ls, [r.lifted for r in rows], "o-", color="#3d8b3d", label="lifted certificate (every delay)")
        a4.plot(Ls, [r.frequency for r in rows], "s-", color="#8b5a3d", label="Kao-Lincoln small-gain test")
        a4.set(xlabel="shortest reaction delay L (s)", ylabel="jitter margin J (s)", ylim=(0, None),
               title=f"delays varying in [L, L + J], period {rows[0].period:g} s")
    _figure_legend(fig, axes)
    return fig, tuple(axes)


def penetration_figure(rows):
    """Hold limits against the number of guided vehicles, instructions synchronous and staggered.

    Parameters
    ----------
    rows : sequence of PenetrationRow
        From :func:`traffic.mixed_study.penetration_study`.

    Returns
    -------
    (fig, ax)
        Solid the exact limit, dashed the certified one (every pattern),
        dotted Prop. 2, crosses the simulated limit; blue synchronous,
        orange staggered (the period at which each driver is refreshed).
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    for timing, colour in (("synchronous", "#3b6fb6"), ("staggered", "#d9822b")):
        mine = sorted((r for r in rows if r.timing == timing), key=lambda r: r.count)
        if not mine:
            continue
        x = [r.count for r in mine]
        ax.plot(x, _finite([r.exact for r in mine]), "-o", ms=4, color=colour, label=f"{timing}: exact (periodic)")
        ax.plot(x, [r.certified for r in mine], "--s", ms=4, mfc="none", color=colour,
                label=f"{timing}: certified (every pattern)")
        ax.plot(x, [r.simulated for r in mine], "x", ms=7, color=colour, label=f"{timing}: simulated")
        if timing == "synchronous" and np.any(np.isfinite([r.prop2 for r in mine])):
            ax.plot(x, [r.prop2 for r in mine], ":^", ms=4, color="0.45", label="synchronous: Prop. 2")
    counts = sorted({r.count for r in rows})
    ax.set_xscale("log")
    ax.set_xticks(counts, [str(c) for c in counts])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set(xlabel="guided vehicles", ylabel="hold limit (s); staggered: each driver's period",
           title="penetration of guidance")
    ax.legend(fontsize=7, loc="best")
    return fig, ax


def drivers_figure(rows, robust=()):
    """Hold limits of random populations of drivers against the spread of their parameters.

    Parameters
    ----------
    rows : sequence of DriversRow
    robust : sequence of RobustRow, optional
        From :func:`traffic.mixed_study.drivers_study`.

    Returns
    -------
    (fig, ax)
        Each population's exact limit (dots) and lifted certificate
        (triangles), and the one certificate for every population of a spread.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    spreads = sorted({r.spread for r in rows})
    step = 0.15 * (np.diff(spreads).min() if len(spreads) > 1 else 0.1) * 100
    for i, w in enumerate(spreads):
        mine = [r for r in rows if r.spread == w]
        x = 100 * w + np.linspace(-step, step, len(mine)) if len(mine) > 1 else np.full(1, 100 * w)
        ax.plot(x, [r.exact for r in mine], "o", ms=4, color="#3b6fb6", label="exact periodic" if i == 0 else None)
        ax.plot(x, [r.lifted for r in mine], "^", ms=4, mfc="none", color="#3d8b3d",
                label="lifted certificate" if i == 0 else None)
    if robust:
        rob = sorted(robust, key=lambda r: r.spread)
        ax.plot([100 * r.spread for r in rob], [r.robust for r in rob], "-D", ms=5, color="#b03a2e",
                label="one certificate for every population")
    ax.set(xlabel="spread of the drivers' parameters (%)", ylabel="hold limit (s)",
           title="drivers who differ (nominal gain)")
    ax.legend(fontsize=7, loc="best")
    return fig, ax


def _seen(ax, x, values, marker, colour, label, none):
    """Markers where the simulator found the boundary; a legend entry saying so where it found none."""
    v = _finite(values)
    if np.any(np.isfinite(v)):
        ax.plot(x, v, marker, ms=7 if marker == "x" else 9, color=colour, label=label)
    else:
        ax.plot([], [], marker, ms=7, color="none", label=none)


def safety_figure(rings, opens=()):
    """Certified safe perturbations and braking depths against the hold, beside the simulated unsafe ones.

    Parameters
    ----------
    rings : sequence of SafetyRow
    opens : sequence of BrakingRow, optional
        From :func:`traffic.safety_study.safety_study`.

    Returns
    -------
    (fig, axes)
        Left, the ring: the paper's perturbation box scaled to the largest
        certified size (linear loop solid, nonlinear OVM dashed) and the least
        scale at which a simulated run braked or collided (crosses), or
        collided (pluses). Right, the open road per guided position: the
        certified head braking depth (linear solid, nonlinear dashed) and
        the least simulated unsafe and colliding depths (crosses, pluses).
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    mine = sorted(rings, key=lambda r: r.delta)
    x = [r.delta for r in mine]
    a1.plot(x, [r.paper_scale for r in mine], "-o", ms=4, color="#3b6fb6", label="certified, linear loop")
    a1.plot(x, [r.nonlinear_scale for r in mine], "--s", ms=4, mfc="none", color="#3b6fb6",
            label="certified, nonlinear OVM")
    _seen(a1, x, [r.unsafe_scale for r in mine], "x", "#c0392b", "simulated: least scale braking or colliding",
          "no simulated brake or collision up to the paper's box")
    _seen(a1, x, [r.collision_scale for r in mine], "+", "#7b241c", "simulated: least scale colliding (brake acting)",
          "no simulated collision up to the paper's box")
    a1.set_yscale("log")
    a1.set(xlabel="longest hold delta (s)", ylabel="scale of the paper's perturbation (7.5 m, 4.5 m/s)",
           title="ring: safe initial perturbation")
    a1.legend(fontsize=7, loc="best")
    colours = ("#3b6fb6", "#d9822b", "#2e8b57", "#8e44ad")
    for k, g in enumerate(sorted({r.guided for r in opens})):
        rows = sorted((r for r in opens if r.guided == g), key=lambda r: r.delta)
        x = [r.delta for r in rows]
        c = colours[k % len(colours)]
        a2.plot(x, [r.depth for r in rows], "-o", ms=4, color=c, label=f"guided {g}: certified, linear")
        a2.plot(x, [r.nonlinear_depth for r in rows], "--s", ms=4, mfc="none", color=c,
                label=f"guided {g}: certified, nonlinear")
        _seen(a2, x, [r.unsafe_depth for r in rows], "x", c, f"guided {g}: simulated brake or collision",
              f"guided {g}: no simulated brake up to a stop")
        _seen(a2, x, [r.collision_depth for r in rows], "+", c, f"guided {g}: simulated collision",
              f"guided {g}: no simulated collision up to a stop")
    a2.set_yscale("log")
    a2.set(xlabel="longest hold delta (s)", ylabel="head braking depth (m/s)", title="open road: safe braking depth")
    if opens:
        a2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig, (a1, a2)
