"""Figures of the studies beyond the paper: they draw study tables and compute nothing."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullLocator

from ._axes import figure_axes, figure_legend, finite, plain_log, plot_seen

__all__ = ["as_they_are_figure", "design_front_figure", "hold_designs_figure", "timing_figure", "penetration_figure",
           "drivers_figure", "safety_figure", "sumo_figure"]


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
    fig, ax = figure_axes(None)
    for family in dict.fromkeys(r.family for r in rows):
        mine = sorted((r for r in rows if r.family == family and r.certified > 0 and np.isfinite(r.cost)),
                      key=lambda r: r.certified)
        ax.plot([r.certified for r in mine], [r.cost for r in mine], marker="o", label=family)
    for i, (label, hold) in enumerate((marks or {}).items()):
        ax.axvline(hold, color="0.5", linestyle=("--", ":")[i % 2], label=f"{label}: {hold} s (simulated)")
    ax.set_yscale("log")
    plain_log(ax.yaxis)
    ax.set(xlabel="certified hold (Prop. 2, s)", ylabel="held cost at that hold", title="cost against certified hold")
    figure_legend(fig, [ax])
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
    simulated = any(np.isfinite(r.simulation) for r in rows if r.designed)
    for family in dict.fromkeys(r.family for r in rows):
        mine = sorted((r for r in rows if r.family == family and r.designed), key=lambda r: r.hold)
        hs = [r.hold for r in mine]
        line, = a1.plot(hs, [r.certified for r in mine], "-o", ms=3, label=f"{family}: certified")
        if any(np.isfinite(r.simulation) for r in mine):
            a1.plot(hs, finite([r.simulation for r in mine]), "--", color=line.get_color(), lw=0.8,
                    label=f"{family}: simulated")
        a2.plot(hs, finite([r.guaranteed_cost for r in mine]), "-o", ms=3, color=line.get_color(),
                label=f"{family}: guaranteed")
        a2.plot(hs, finite([r.cost for r in mine]), ":", color=line.get_color(), lw=0.8,
                label=f"{family}: held, periodic")
    # "simulated" only where something was (hold_designs(..., simulate=False) runs no simulation)
    a1.set(xlabel="hold designed for (s)", ylabel="hold limit (s)",
           title="certified (lifted) and simulated limits" if simulated else "certified (lifted) limits")
    a2.set(xlabel="hold designed for (s)", ylabel="cost (paper's H2 weights)", yscale="log",
           title="cost of every hold pattern up to the hold")
    plain_log(a2.yaxis)
    figure_legend(fig, (a1, a2))
    return fig, (a1, a2)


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
        line, = a2.plot([p.mean for p in mine], finite([p.cost for p in mine]), style, ms=3, label=label)
        a3.plot([p.mean for p in mine], [p.converged / p.runs for p in mine], style, ms=3, color=line.get_color(),
                label=label)
        a2.axvline(lim.get((family, spread), np.nan), color=line.get_color(), lw=0.6, ls=":")
        a3.axvline(sure.get((family, spread), np.nan), color=line.get_color(), lw=0.8, ls="-.")
    for ax in (a2, a3):
        ax.axvline(certified, color="#3d8b3d", lw=1.0, label="certified hold (every pattern)")
        ax.axvline(periodic, color="k", lw=0.8, ls="--", label="exact periodic limit")
        ax.set(xlabel="mean hold (s)", xlim=(0, right))
    a2.set(yscale="log", ylabel="expected cost (linearised loop)", title="expected cost (dotted: mean-square limits)")
    plain_log(a2.yaxis)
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
    figure_legend(fig, axes)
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
        ax.plot(x, finite([r.exact for r in mine]), "-o", ms=4, color=colour, label=f"{timing}: exact (periodic)")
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
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    spreads = sorted({r.spread for r in rows})
    for i, w in enumerate(spreads):
        # every population at its own spread (shifted sideways they looked like other spreads), see-through
        mine = [r for r in rows if r.spread == w]
        x = np.full(len(mine), 100 * w)
        ax.plot(x, [r.exact for r in mine], "o", ms=5, alpha=0.5, color="#3b6fb6",
                label="exact periodic, each population" if i == 0 else None)
        ax.plot(x, [r.lifted for r in mine], "^", ms=5, mfc="none", alpha=0.7, color="#3d8b3d",
                label="lifted certificate, each population" if i == 0 else None)
    ax.set_xticks([100 * w for w in spreads], [f"{100 * w:g}" for w in spreads])
    if robust:
        rob = sorted(robust, key=lambda r: r.spread)
        ax.plot([100 * r.spread for r in rob], [r.robust for r in rob], "-D", ms=5, color="#b03a2e",
                label="one certificate for every population")
    ax.set(xlabel="spread of the drivers' parameters (%)", ylabel="hold limit (s)",
           title="drivers who differ (nominal gain)")
    figure_legend(fig, [ax])
    return fig, ax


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
    plot_seen(a1, x, [r.unsafe_scale for r in mine], "x", "#c0392b", "simulated: least scale braking or colliding",
              "no simulated brake or collision up to the paper's box")
    plot_seen(a1, x, [r.collision_scale for r in mine], "+", "#7b241c",
              "simulated: least scale colliding (brake acting)", "no simulated collision up to the paper's box")
    a1.set_yscale("log")
    plain_log(a1.yaxis)
    a1.set(xlabel="longest hold delta (s)", ylabel="scale of the paper's perturbation (7.5 m, 4.5 m/s)",
           title="ring: safe initial perturbation")
    # beside the panel: inside it covered the nonlinear curve
    a1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    colours = ("#3b6fb6", "#d9822b", "#2e8b57", "#8e44ad")
    for k, g in enumerate(sorted({r.guided for r in opens})):
        rows = sorted((r for r in opens if r.guided == g), key=lambda r: r.delta)
        x = [r.delta for r in rows]
        c = colours[k % len(colours)]
        a2.plot(x, [r.depth for r in rows], "-o", ms=4, color=c, label=f"guided {g}: certified, linear")
        a2.plot(x, [r.nonlinear_depth for r in rows], "--s", ms=4, mfc="none", color=c,
                label=f"guided {g}: certified, nonlinear")
        plot_seen(a2, x, [r.unsafe_depth for r in rows], "x", c, f"guided {g}: simulated brake or collision",
              f"guided {g}: no simulated brake up to a stop")
        plot_seen(a2, x, [r.collision_depth for r in rows], "+", c, f"guided {g}: simulated collision",
              f"guided {g}: no simulated collision up to a stop")
    a2.set_yscale("log")
    plain_log(a2.yaxis)
    a2.set(xlabel="longest hold delta (s)", ylabel="head braking depth (m/s)", title="open road: safe braking depth")
    if opens:
        a2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig, (a1, a2)


def sumo_figure(limits, runs):
    """Both simulators' speed spreads against the hold, one panel per ring, beside its limits.

    Parameters
    ----------
    limits : sequence of SumoLimitRow
    runs : sequence of SumoRunRow
        From :func:`traffic.sumo_study.sumo_study`.

    Returns
    -------
    (fig, axes)
        Speed spread over the last 60 s (m/s) against the hold (s): circles
        ours, squares SUMO, filled where every run converged, crosses at the
        top where runs stopped early (a collision: no last 60 s); the runs
        without guidance at hold 0; vertical lines the exact (solid), lifted
        (dashed) and Prop. 2 (dotted) limits.
    """
    names = [r.road for r in limits]
    fig, axes = plt.subplots(1, len(names), figsize=(5.2 * len(names), 3.8), constrained_layout=True, squeeze=False)
    for ax, lim in zip(axes[0], limits):
        for engine, marker, colour in (("numba", "o", "#3b6fb6"), ("sumo", "s", "#d9822b")):
            mine = sorted((r for r in runs if r.road == lim.road and r.engine == engine), key=lambda r: r.fraction)
            label = "ours (dt 0.01 s)" if engine == "numba" else "SUMO (dt 0.1 s)"
            guided = [r for r in mine if r.fraction > 0]
            # no line to the unguided runs: no guidance is not a hold of 0 s
            ax.plot([r.hold for r in guided], [r.speed_spread for r in guided], "-", color=colour, lw=0.8)
            top = max((x.speed_spread for x in runs if np.isfinite(x.speed_spread)), default=1.0)
            for r in mine:
                x = 0.0 if r.fraction == 0 else r.hold
                if np.isfinite(r.speed_spread):
                    ax.plot(x, r.speed_spread, marker, color=colour, ms=6,
                            mfc=colour if r.verdict == "converged" else "none")
                else:  # a run stopped early (a collision) has no last 60 s: marked at the top, not left out
                    ax.plot(x, 1.05 * top, "x", color=colour, ms=8, mew=2)
            ax.plot([], [], marker + "-", color=colour, mfc="none", lw=0.8, label=label)
        ax.plot([], [], "o", color="0.3", label="filled: every run converged")
        if any(not np.isfinite(r.speed_spread) for r in runs if r.road == lim.road):
            ax.plot([], [], "x", color="0.3", mew=2, label="runs stopped early (collided): no last 60 s")
        for value, style, what in ((lim.exact, "-", "exact periodic limit"), (lim.lifted, "--", "lifted certificate"),
                                   (lim.lk, ":", "Prop. 2 certificate")):
            ax.axvline(value, color="0.4", ls=style, lw=1, label=what)
        ax.set(xlabel="hold (s); 0: no guidance", ylabel="speed spread, last 60 s (m/s)",
               title=f"{lim.road}: exact {lim.exact:.2f} s, lifted {lim.lifted:.2f} s, Prop. 2 {lim.lk:.2f} s")
    figure_legend(fig, axes[0])
    return fig, axes[0]


def as_they_are_figure(steps, quanta=(), bounds=()):
    """Drivers as they are: holds against the action step, bands against the quantum, boxes against the bounds.

    Parameters
    ----------
    steps, quanta, bounds : sequences of ActionStepRow, QuantumRow, BoundsRow
        From :func:`traffic.as_they_are.action_step_study`.

    Returns
    -------
    (fig, axes)
        Left: the exact periodic (solid) and certified (dashed; 0: none) holds
        against the drivers' action step, and the hold run, its marker filled
        where every run converged (circles ours, squares SUMO, a cross where a
        run collided). Middle: the certified band of the speed (dashed), the
        exact periodic worst case (solid) and the runs' worst end (dots)
        against the quantum. Right: the box never saturated, as a fraction of
        the paper's perturbation, against the lower bound.
    """
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), constrained_layout=True)
    ax = axes[0]
    rows = sorted(steps, key=lambda r: r.action_step)
    T = [r.action_step for r in rows]
    ax.plot(T, [r.exact for r in rows], "-", marker=".", color="0.2", label="exact periodic limit")
    ax.plot(T, [r.certified for r in rows], "--", marker=".", color="#3b6fb6",
            label="certified, every pattern and clock offset (0: none)")
    for r in rows:
        for verdict, hit, marker, colour, dx in ((r.ours, r.ours_collided, "o", "#3b6fb6", -0.015),
                                                 (r.sumo, r.sumo_collided, "s", "#d9822b", 0.015)):
            if verdict in ("not run", "no stable hold"):
                continue
            ax.plot(r.action_step + dx, r.hold, "x" if hit else marker, color=colour, ms=7, mew=2 if hit else 1,
                    mfc=colour if verdict == "converged" else "none")
    ax.plot([], [], "o", color="#3b6fb6", mfc="none", label="run at 0.9 x, ours")
    ax.plot([], [], "s", color="#d9822b", mfc="none", label="run at 0.9 x, SUMO")
    ax.plot([], [], "x", color="0.3", mew=2, label="a run collided")
    ax.set(xlabel="drivers' action step T (s)", ylabel="hold of the instruction (s)",
           title="drivers who decide every T s", ylim=(0, None))
    ax.legend(frameon=False, fontsize=8)
    ax = axes[1]
    q = sorted(quanta, key=lambda r: r.quantum)
    if q:
        Q = [r.quantum for r in q]
        ax.plot(Q, [r.dv for r in q], "--", color="#3b6fb6", label="certified band, every hold pattern")
        ax.plot(Q, [r.periodic_dv for r in q], "-", color="0.2", label="exact worst case, periodic holds")
        ax.plot(Q, [r.run_dv for r in q], "o", color="#d9822b", label="runs' worst, last 60 s")
        ax.set_yscale("log")
        plain_log(ax.yaxis)
        ax.set(xlabel="quantum Q of the instruction (m/s^2)", ylabel="largest speed deviation (m/s)",
               title=f"rounded instructions, hold {q[0].hold:g} s")
        ax.legend(frameon=False, fontsize=8)
    ax = axes[2]
    b = sorted(bounds, key=lambda r: r.lo)
    if b:
        ax.plot([r.lo for r in b], [r.scale for r in b], "-", color="#3b6fb6", lw=0.8)
        for r, marker in zip(b, "osD^v<>"):
            ax.plot(r.lo, r.scale, marker, color="#3b6fb6",
                    label=f"[{r.lo:g}, {r.hi:g}]: {r.converged} of {r.trajectories} corners converge")
        ax.set(xlabel="lower bound of the acceleration (m/s^2)", ylabel="box never saturated (x the paper's)",
               title=f"comfortable accelerations, hold {b[0].hold:g} s", ylim=(0, 1.3 * max(r.scale for r in b)))
        ax.legend(frameon=False, fontsize=8, loc="upper left")
    return fig, axes
