"""Every figure the project draws: titled panels, labelled axes, and no text on top of other text.

The check measures each text's extent through matplotlib's renderer, so a figure whose tick
labels, legends, titles or axis labels collide (or leave the canvas) fails here.
"""

import dataclasses
import itertools
import math

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import traffic  # noqa: E402
from traffic import plots, studies  # noqa: E402
from traffic.design import FrontRow  # noqa: E402
from traffic.waves import WaveRow  # noqa: E402


def _in_view(loc, lim):
    lo, hi = sorted(lim)
    tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
    return lo - tol <= loc <= hi + tol


def _boxes(fig):
    """(name, extent) of every visible text outside a legend, and of every legend."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    out = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        texts = [("title", t) for t in (ax.title, ax._left_title, ax._right_title)]
        texts += [("xlabel", ax.xaxis.label), ("ylabel", ax.yaxis.label)]
        if ax.xaxis.get_visible():
            texts += [("xtick", t) for t in ax.get_xticklabels(which="both")
                      if _in_view(t.get_position()[0], ax.get_xlim())]
        if ax.yaxis.get_visible():
            texts += [("ytick", t) for t in ax.get_yticklabels(which="both")
                      if _in_view(t.get_position()[1], ax.get_ylim())]
        for kind, t in texts:
            if t.get_visible() and t.get_text().strip():
                out.append((f"{kind} {t.get_text()!r}", t.get_window_extent(r)))
        if ax.get_legend() is not None:
            out.append(("legend", ax.get_legend().get_window_extent(r)))
    out += [("figure legend", leg.get_window_extent(r)) for leg in fig.legends]
    return out


def assert_readable(fig):
    boxes = _boxes(fig)
    canvas = fig.bbox
    for name, box in boxes:
        assert box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1 and box.y0 >= canvas.y0 - 1 \
            and box.y1 <= canvas.y1 + 1, f"{name} leaves the figure"
    for (a, ba), (b, bb) in itertools.combinations(boxes, 2):
        w = min(ba.x1, bb.x1) - max(ba.x0, bb.x0)
        h = min(ba.y1, bb.y1) - max(ba.y0, bb.y0)
        assert w <= 1 or h <= 1, f"{a} overlaps {b}"
    for ax in fig.axes:
        if ax.get_visible() and ax.get_label() != "<colorbar>" and ax.get_xlabel():
            assert ax.get_title() or any(o.get_title() for o in fig.axes if o.bbox.overlaps(ax.bbox)), \
                f"the panel of {ax.get_xlabel()!r} has no title"
            assert ax.get_ylabel() or ax.get_yticklabels() == [] or ax.get_label() == "twin", "a y axis without label"
    _assert_honest(fig)
    plt.close(fig)


def _assert_honest(fig):
    """No twin axes (unlike scales drawn over each other look like agreement), no legend over the data, and a
    logarithmic axis with at least two labelled ticks (one label does not say the scale)."""
    r = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    for a, b in itertools.combinations(panels, 2):
        assert not np.allclose(a.get_position().bounds, b.get_position().bounds), \
            f"twin axes: {a.get_ylabel()!r} and {b.get_ylabel()!r} drawn on one panel"
    for ax in panels:
        legend = ax.get_legend()
        if legend is not None:
            box = legend.get_window_extent(r)
            for line in ax.get_lines():
                xy = np.column_stack(line.get_data()).astype(float)
                xy = xy[np.all(np.isfinite(xy), axis=1)]
                if len(xy) and line.get_visible():
                    points = ax.transData.transform(xy)
                    inside = (points[:, 0] > box.x0) & (points[:, 0] < box.x1) & (points[:, 1] > box.y0) & (
                        points[:, 1] < box.y1)
                    assert not inside.any(), f"the legend of {ax.get_title()!r} covers {line.get_label()!r}"
        for axis, lim, ticks in ((ax.xaxis, ax.get_xlim(), ax.get_xticklabels(which="both")),
                                 (ax.yaxis, ax.get_ylim(), ax.get_yticklabels(which="both"))):
            if axis.get_scale() == "log" and axis.get_visible():
                where = (lambda t: t.get_position()[0]) if axis is ax.xaxis else (lambda t: t.get_position()[1])
                shown = {t.get_text() for t in ticks if t.get_text().strip() and _in_view(where(t), lim)}
                assert len(shown) >= 2, f"a log axis of {ax.get_title()!r} with {len(shown)} labelled tick(s)"


def test_the_checker_sees_an_overlap():
    fig, ax = plt.subplots(figsize=(2, 2), constrained_layout=True)
    ax.set_xticks(np.linspace(0, 1, 30))
    ax.set(title="t", xlabel="x (s)", ylabel="y (s)")
    with pytest.raises(AssertionError, match="overlaps"):
        assert_readable(fig)


def test_the_checker_sees_what_misleads():
    def panel():
        fig, ax = plt.subplots(figsize=(4, 3), constrained_layout=True)
        ax.set(title="t", xlabel="x (s)", ylabel="y (s)")
        return fig, ax

    fig, ax = panel()
    ax.plot([0, 1], [0, 1])
    ax.twinx().set_ylabel("other (s)")
    with pytest.raises(AssertionError, match="twin axes"):
        assert_readable(fig)
    fig, ax = panel()
    ax.plot(np.linspace(0, 1, 50), np.full(50, 0.5), label="data")
    ax.legend(loc="center")
    with pytest.raises(AssertionError, match="covers"):
        assert_readable(fig)
    fig, ax = panel()
    ax.plot([1, 2], [0.5, 4.0])
    ax.set_yscale("log")
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # as the wave figure had it: "10^0" alone
    with pytest.raises(AssertionError, match="log axis"):
        assert_readable(fig)


@pytest.fixture(scope="module")
def sims():
    ring = traffic.RingRoad(8, 160.0)
    K = ring.h2_controller()
    open_road = traffic.OpenRoad(n=6, guided=3)
    return {
        "ring": traffic.simulate(ring, K, 1.0, trajectories=1, horizon=60.0, settle=0.0, diverge=0.0),
        "uncontrolled": traffic.simulate(ring, None, 1.0, trajectories=1, horizon=60.0, settle=0.0, diverge=0.0),
        "open": traffic.simulate(open_road, open_road.h2_controller(), 1.0, trajectories=1, horizon=200.0,
                                 record_every=0.1, head=traffic.HeadBrake(2.0, 10.0), perturbation=(0.0, 0.0)),
    }


def test_diagrams(sims):
    for name, sim in sims.items():
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        plots.time_space(sim, None if name == "open" else 160.0, ax=a1)
        plots.time_velocity(sim, guided=sim.guided, ax=a2)
        assert_readable(fig)


def test_an_open_road_diagram_shows_a_small_dip_and_fits_the_transient(sims):
    sim = sims["open"]
    fig, ax = plots.time_space(sim, None)
    lo, hi = ax.collections[0].get_clim()
    v_star = sim.equilibrium[1]
    assert lo > v_star - 3 and hi < v_star + 1  # a 2 m/s dip spans most of the colour scale
    assert ax.get_xlim()[1] < 0.6 * sim.times[-1]  # the wave has passed long before the horizon
    plt.close(fig)


def test_simulation_and_search_plot_methods(sims):
    ax = sims["ring"].plot()
    assert ax.get_ylabel() == "velocity (m/s)"
    assert_readable(ax.figure)
    ring = traffic.RingRoad(8, 160.0)
    lim = traffic.simulation_hold_limit(ring, ring.h2_controller(), 0.05, trajectories=2, horizon=60.0)
    ax = lim.plot()
    assert [t.get_text() for t in ax.get_yticklabels()] == ["converged", "diverging", "inconclusive"]
    assert_readable(ax.figure)


def _sensitivity_rows(parameters):
    return [studies.SensitivityRow(p, v, 1.0 + 0.1 * i, 1.5 + 0.1 * i, 0.8, 1e-3 * (i + 1), -0.1 * i, "diverging")
            for p in parameters for i, v in enumerate(studies.SENSITIVITY_SWEEPS.get(p, (1, 2, 3, 4, 5, 6, 7)))]


def test_study_figures():
    assert_readable(plots.sensitivity_figure(_sensitivity_rows(studies.SENSITIVITY_SWEEPS))[0])
    assert_readable(plots.sensitivity_figure(_sensitivity_rows(["joint"]))[0])
    design = [studies.DesignRow(d, o, True, 2.0 + d, 1.5 + d, (1.0,), "diverging")
              for d in (1, 3) for o in ("feasibility", "max_margin")]
    fig, ax = plots.design_figure(design, dict(zip(range(1, 9), studies.PAPER_TABLE_III)))
    paper = [line for line in ax.get_lines() if line.get_label() == "paper: simulation"][0]
    # the paper's values at their own Delta_in: 2.71 at 1 s and 4.55 at 3 s (not 3.33, its 2 s value)
    assert list(paper.get_xdata()) == [1, 3] and list(paper.get_ydata()) == [2.71, 4.55]
    assert_readable(fig)
    errors = [studies.ErrorRow(v, 1.0 + v, 2.0 + v, 1.6 - v, 1.0 - v) for v in (0.0, 0.1, 0.2)]
    assert_readable(plots.human_error_figure(errors, errors, errors)[0])
    parts = [studies.LyapunovPartsRow(p, v, 10.0 + v, 2.0, 1.0, 1e-3) for p in ("length", "n", "v_max", "alpha")
             for v in studies.SENSITIVITY_SWEEPS[p]]
    assert_readable(plots.lyapunov_parts_figure(parts)[0])
    s = np.linspace(0, 40, 100)
    assert_readable(plots.ov_function_figure(s, np.clip(s - 5, 0, 30), (20, 15), (20, 15))[0])
    assert_readable(plots.gain_profile_figure({"H2": np.ones((1, 40)), "Cor. 1": np.ones((1, 40))})[0])
    waves = [WaveRow(0, 0.0, 1.2, 1.1, math.inf, math.nan)] + [
        WaveRow(p, h, 0.5 + h / 10, 0.6, 5.0 + h, 2.0) for p in (1, 5, 10) for h in (0.5, 1.0, 1.5)]
    assert_readable(plots.wave_figure(waves)[0])
    front = [FrontRow(f, x, 2.0 + x, 1.0 + x, 1.5 + x, 10.0 * (x + 1), 1.0) for f in ("H2 x k_mult", "lqrd")
             for x in (0.1, 0.5, 1.0)]
    assert_readable(plots.design_front_figure(front, {"H2 x 0.2": 4.78, "Cor. 1": 4.55})[0])


def test_the_study_figures_are_honest():
    from traffic.hold_designs import HoldDesignRow
    from traffic.mixed_study import DriversRow, PenetrationRow, RobustRow
    from traffic.safety_study import BrakingRow, SafetyRow
    from traffic.timing_study import JitterRow, TimingLimitRow, TimingRow

    nan = math.nan
    unsimulated = [HoldDesignRow(h, f, True, 0.9 * h, 1.2 * h, nan, 3.0 + h, 3.5 + h, 1.0, 0.5, "")
                   for h in (1.0, 2.0, 4.0) for f in ("H2", "lifted")]
    fig, (left, _) = plots.hold_designs_figure(unsimulated)
    assert "simulated" not in left.get_title()  # nothing was simulated: the title does not say so
    assert_readable(fig)
    simulated = [dataclasses.replace(r, simulation=0.95 * r.hold) for r in unsimulated]
    fig, (left, _) = plots.hold_designs_figure(simulated)
    assert "simulated" in left.get_title()
    assert_readable(fig)
    limits = [TimingLimitRow("certified", 0.0, 1.66), TimingLimitRow("periodic", 0.0, 1.667),
              TimingLimitRow("uniform", 0.5, 1.8, 1.79), TimingLimitRow("uniform", 1.0, 1.28, 1.27),
              TimingLimitRow("exponential", 0.0, 0.71, 0.71)]
    points = [TimingRow(f, w, m, 0.5 + m / 2, 5.0 + m, 9, 10, 0) for f, w in (("uniform", 0.5), ("uniform", 1.0),
                                                                         ("exponential", 0.0))
              for m in (0.5, 1.0, 1.5)]
    jitter = [JitterRow(L, 1.0, 0.2 - L / 4, 0.25 - L / 4, 0.3 - L / 4, 1.0) for L in (0.0, 0.2, 0.4)]
    assert_readable(plots.timing_figure(limits, points, jitter)[0])
    pen = [PenetrationRow(",".join(map(str, range(1, c + 1))), c, t, 1.6 + c / 10, 1.5 + c / 10, nan, 1.55 + c / 10,
                          1.0) for c in (1, 2, 4) for t in ("synchronous", "staggered")]
    assert_readable(plots.penetration_figure(pen)[0])
    drivers = [DriversRow(w, p, 1.6 - w - p / 100, 1.5 - w - p / 100, 1.0) for w in (0.0, 0.05, 0.1) for p in range(4)]
    fig, ax = plots.drivers_figure(drivers, [RobustRow(w, 4, 1.4 - w, 1.5 - w, 1.0) for w in (0.0, 0.05, 0.1)])
    # every population is drawn at its own spread, not beside it
    xs = {float(x) for line in ax.get_lines() for x in line.get_xdata()}
    assert xs <= {0.0, 5.0, 10.0}
    assert_readable(fig)
    rings = [SafetyRow(d, 0.5 / d, 1.0, 0.05 / d, "spacing 1", 0.8 / d, math.inf, 1.0) for d in (0.5, 1.0, 1.5)]
    opens = [BrakingRow(g, d, 4.0 / d, 1.0 / d, 6.0 / d, math.inf, 1.0) for g in (1, 5) for d in (0.5, 1.0, 1.5)]
    assert_readable(plots.safety_figure(rings, opens)[0])


def test_a_collided_run_is_drawn_up_to_its_collision():
    import warnings

    ring = traffic.RingRoad(8, 160.0)
    # a hold far beyond the ring's periodic limit (2.04 s): the run ends in a collision
    sim = traffic.simulate(ring, ring.h2_controller(), 3.5, trajectories=1, horizon=200.0, settle=0.0, diverge=0.0)
    assert sim.collided[0]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "All-NaN slice" from the frames after the collision
        plots.time_space(sim, ring.length, ax=a1)
        plots.time_velocity(sim, guided=sim.guided, ax=a2)
    assert "collided at" in a1.get_title() and a1.get_xlim()[1] < 200.0
    assert len(a2.get_lines()) > 1
    assert_readable(fig)


def test_the_sumo_figure_marks_runs_that_stopped_early():
    from traffic.sumo_study import SumoLimitRow, SumoRunRow

    limits = [SumoLimitRow("ring", 1.8, 1.79, 1.2, -0.2, 1.0)]
    runs = [SumoRunRow("ring", e, f, h, v, c, 5, spread, 0.0, 1.0)
            for e in ("numba", "sumo")
            for f, h, v, c, spread in ((0.0, math.nan, "diverging", 0, 8.0), (0.5, 0.9, "converged", 5, 0.0),
                                       (1.3, 2.34, "diverging", 0, 9.0 if e == "numba" else math.nan))]
    fig, (ax,) = plots.sumo_figure(limits, runs)
    crosses = [line for line in ax.lines if line.get_marker() == "x" and len(line.get_xdata())]
    assert len(crosses) == 1 and crosses[0].get_xdata()[0] == 2.34 and crosses[0].get_ydata()[0] > 9.0
    assert any("stopped early" in t.get_text() for t in fig.legends[0].get_texts())
    _assert_honest(fig)
    plt.close(fig)
