"""``traffic reproduce``: the paper's whole numerical section into one directory and one report.

Every study runs through :mod:`traffic.sweep` (resumable, in parallel or on
a cluster), every table is written as CSV, every figure as PNG, and
``report.md`` sets each number the paper quotes beside ours with the
difference, and says in a sentence or two, with numbers computed in this
run, why they differ where they do.
"""

from __future__ import annotations

import math
import pathlib
import time
from dataclasses import dataclass, field

import numpy as np

from . import plots, studies, sweep
from .limits import hold_limits
from .ring import RingRoad
from .simulate import SEARCH_UPPER, simulate, simulation_hold_limit
from .tables import write_csv

__all__ = ["Plan", "FULL", "QUICK", "HeadlineRow", "reproduce"]


@dataclass(frozen=True)
class Plan:
    """What one run computes: the grids of every study.

    Attributes
    ----------
    trajectories : int
        Simulated perturbations per hold (the paper: 50).
    horizon : float
        Simulated time per run (s; the paper's 300).
    deltas : tuple of float
        Table III's ``Delta_in``.
    sensitivity : dict
        Fig. 4(a)'s parameters and values.
    joint : tuple of int
        Fig. 4(b)'s scenarios (:data:`traffic.studies.JOINT_SCENARIOS`).
    parts : tuple of str
        Fig. 5's parameters (their sensitivity values).
    d_nv, d_v, sigma : tuple of float
        Fig. 8's error levels and reaction delays.
    lk_delay : bool
        The LK reaction-delay certificate in Fig. 8 (about a minute per level).
    """

    trajectories: int
    horizon: float
    deltas: tuple
    sensitivity: dict
    joint: tuple
    parts: tuple = ("length", "n", "v_max", "alpha")
    d_nv: tuple = (0.0, 0.05, 0.1, 0.2, 0.3)
    d_v: tuple = (0.0, 0.04, 0.08, 0.12, 0.13, 0.14)
    sigma: tuple = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
    lk_delay: bool = True
    name: str = field(default="full")


FULL = Plan(50, 300.0, (1, 2, 3, 4, 5, 6, 7, 8), dict(studies.SENSITIVITY_SWEEPS), (1, 2, 3, 4, 5, 6, 7))
QUICK = Plan(10, 150.0, (1, 3), {"alpha": (0.4, 0.6, 0.8), "v_max": (26.0, 30.0, 34.0), "k_mult": (0.2, 1.0)},
             (1, 4, 7), d_nv=(0.0, 0.1, 0.2), d_v=(0.0, 0.08, 0.13), sigma=(0.0, 0.2), lk_delay=False, name="quick")


@dataclass(frozen=True)
class HeadlineRow:
    """The default ring's hold limits (s) by every method, with the paper's text convention beside them."""

    exact: float
    lifted: float
    lk: float
    lyapunov: float
    simulation: float
    exact_text_convention: float
    string_stability: float
    stable_at_1_59: bool
    stable_at_2_29: bool


def _headline(out: pathlib.Path, plan: Plan) -> HeadlineRow:
    def compute(_key):
        ring = RingRoad()
        K = ring.h2_controller()
        lim = hold_limits(ring, K)
        opts = dict(trajectories=plan.trajectories, horizon=plan.horizon)
        sim = simulation_hold_limit(ring, K, bracket="exact", **opts).delta
        text = hold_limits(ring, ring.h2_controller(convention="text"), lifted=False).exact
        verdicts = [simulate(ring, K, h, record_every=None, **opts).stable for h in (1.59, 2.29)]
        return HeadlineRow(lim.exact, lim.lifted, lim.lk, lim.lyapunov, sim, text, lim.string_stability, *verdicts)

    return sweep.resume(out / "headline.jsonl", HeadlineRow, ["default"], lambda r: "default", compute)[0]


def _diagrams(out: pathlib.Path, plan: Plan) -> list[str]:
    """Figs. 2 and 3: the uncontrolled ring and holds of 1.59 s and 2.29 s."""
    import matplotlib.pyplot as plt

    ring = RingRoad()
    K = ring.h2_controller()
    names = []
    runs = (("fig2_uncontrolled", None, 1.0), ("fig3_hold_1.59", K, 1.59), ("fig3_hold_2.29", K, 2.29))
    for name, gain, hold in runs:
        sim = simulate(ring, gain, hold, trajectories=1, horizon=plan.horizon, settle=0.0, diverge=0.0)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        title = "uncontrolled" if gain is None else None
        plots.time_space(sim, ring.length, title=title, ax=a1)
        plots.time_velocity(sim, guided=None if gain is None else 1, title=title, ax=a2)
        names.append(_save(fig, out, name))
    return names


def _save(fig, out: pathlib.Path, name: str) -> str:
    import matplotlib.pyplot as plt

    fig.savefig(out / f"{name}.png", dpi=110)
    plt.close(fig)
    return f"{name}.png"


def reproduce(out, *, quick: bool = False, jobs: int = 1, scheduler: str | None = None,
              progress: bool | None = None, plan: Plan | None = None) -> pathlib.Path:
    """Run every study of the paper's numerical section and write the figures, tables and report.

    Parameters
    ----------
    out : path
        Directory; its rows are resumed from (a second run finishes in seconds).
    quick : bool, optional
        Coarse grids (:data:`QUICK`) instead of the paper's (:data:`FULL`).
    jobs : int, optional
        Local worker processes of the sweeps (0: every core).
    scheduler : str, optional
        A Dask distributed scheduler's address instead.
    progress : bool, optional
        Progress bars on stderr (default: when stderr is a terminal).
    plan : Plan, optional
        Grids of one's own (instead of `quick`).

    Returns
    -------
    pathlib.Path
        ``out / "report.md"``.
    """
    import matplotlib

    matplotlib.use("Agg")
    plan = plan or (QUICK if quick else FULL)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ring = RingRoad()
    opts = dict(trajectories=plan.trajectories, horizon=plan.horizon)
    times: dict[str, float] = {}

    def stage(name, fn):
        t0 = time.perf_counter()
        value = fn()
        times[name] = time.perf_counter() - t0
        return value

    with sweep.config(jobs, scheduler, progress):
        head = stage("headline limits", lambda: _headline(out, plan))
        diagrams = stage("Figs. 2-3 diagrams", lambda: _diagrams(out, plan))
        t3 = stage("Table III", lambda: studies.table_iii(ring, plan.deltas, checkpoint=out / "table_iii.jsonl",
                                                          **opts))
        sens = stage("Fig. 4(a), Table II", lambda: sum(
            (studies.sensitivity(p, v, checkpoint=out / "sensitivity.jsonl", **opts)
             for p, v in plan.sensitivity.items()), ()))
        joint = stage("Fig. 4(b)", lambda: studies.sensitivity("joint", plan.joint, checkpoint=out / "joint.jsonl",
                                                               **opts))
        parts = stage("Fig. 5", lambda: sum((studies.lyapunov_parts(p, checkpoint=out / "parts.jsonl")
                                             for p in plan.parts), ()))
        mag = stage("Fig. 8 d_nv", lambda: studies.magnitude_error_study(
            ring, plan.d_nv, checkpoint=out / "magnitude.jsonl", **opts))
        van = stage("Fig. 8 d_v", lambda: studies.vanishing_error_study(
            ring, plan.d_v, checkpoint=out / "vanishing.jsonl", **opts))
        dly = stage("Fig. 8 Sigma", lambda: studies.reaction_delay_study(
            ring, plan.sigma, lk=plan.lk_delay, checkpoint=out / "reaction_delay.jsonl", **opts))
    t0 = time.perf_counter()
    figures = dict(zip(("fig2", "fig3a", "fig3b"), diagrams))
    for name, rows in (("headline", [head]), ("table_iii", t3), ("sensitivity", sens), ("joint", joint),
                       ("lyapunov_parts", parts), ("magnitude_error", mag), ("vanishing_error", van),
                       ("reaction_delay", dly)):
        write_csv(rows, out / f"{name}.csv")
    figures["table_iii"] = _save(plots.design_figure(t3, studies.PAPER_TABLE_III)[0], out, "table_iii")
    figures["fig4a"] = _save(plots.sensitivity_figure(sens)[0], out, "fig4a_sensitivity")
    figures["fig4b"] = _save(plots.sensitivity_figure(joint)[0], out, "fig4b_joint")
    figures["fig5"] = _save(plots.lyapunov_parts_figure(parts)[0], out, "fig5_lyapunov_parts")
    ovm, (s_star, v_star) = ring.ovm, ring.equilibrium
    s = np.linspace(0.0, 1.2 * ovm.s_go, 400)
    mid = (ovm.s_st + ovm.s_go) / 2
    figures["fig6"] = _save(plots.ov_function_figure(s, ovm.V(s), (s_star, v_star), (mid, float(ovm.V(mid))))[0],
                            out, "fig6_ov_function")
    gains = {"H2 (default)": ring.h2_controller()}
    best = [r for r in t3 if r.delta_in == 3 and r.gain]
    if best:
        gains["Cor. 1, Delta_in = 3"] = best[0].gain
    figures["fig7"] = _save(plots.gain_profile_figure(gains)[0], out, "fig7_gain_profiles")
    figures["fig8"] = _save(plots.human_error_figure(mag, van, dly)[0], out, "fig8_human_error")
    times["figures and tables"] = time.perf_counter() - t0
    report = out / "report.md"
    report.write_text(_report(plan, head, t3, sens, joint, van, dly, figures, times, jobs, scheduler))
    return report


def _sim(paper: float, ours: float) -> str:
    """``ours | difference`` cells of a simulated limit (the top of the paper's search range is a bound)."""
    if ours >= SEARCH_UPPER:
        return f">= {SEARCH_UPPER:.2f} | (top of the search range)"
    return f"{ours:.2f} | {ours - paper:+.2f}"


def _report(plan, head, t3, sens, joint, van, dly, figures, times, jobs, scheduler) -> str:
    where = f"Dask scheduler {scheduler}" if scheduler else f"{jobs or 'every'} local process(es)"
    lines = [
        "# The paper's numerical section, reproduced",
        "",
        f"Plan: **{plan.name}** ({plan.trajectories} trajectories of {plan.horizon:g} s per hold), run on {where}.",
        "Every number below was computed by this run (`traffic reproduce`); the rows are in the CSV files",
        "beside this report and resume on the next run.",
        "",
        "## Paper against ours",
        "",
        "| quantity | paper | ours | difference |",
        "|---|---|---|---|",
        f"| default ring, simulation hold limit (s) | 1.66 | {_sim(1.66, head.simulation)} |",
        f"| Fig. 3: hold 1.59 s is stable | yes | {'yes' if head.stable_at_1_59 else 'no'} | |",
        f"| Fig. 3: hold 2.29 s is unstable | yes | {'yes' if not head.stable_at_2_29 else 'no'} | |",
    ]
    for d, paper in zip(range(1, 9), studies.PAPER_TABLE_III):
        mine = [r for r in t3 if r.delta_in == d and r.objective == "feasibility"]
        if mine:
            lines.append(f"| Table III, Delta_in = {d} s, simulation (s) | {paper:.2f} | "
                         f"{_sim(paper, mine[0].simulation)} |")
    kmult = {r.value: r for r in sens if r.parameter == "k_mult"}
    for k, paper in studies.PAPER_K_MULT.items():
        if k in kmult:
            lines.append(f"| H2 x k_mult = {k:g}, simulation (s) | {paper:.2f} | {_sim(paper, kmult[k].simulation)} |")
    for p, (lyap, ovm) in studies.table_ii(sens).items():
        ref_l, ref_o = studies.PAPER_TABLE_II[p]
        lines.append(f"| Table II, {p}: Lyapunov bound (min, max) | {ref_l[0]:.3g}, {ref_l[1]:.3g} "
                     f"| {lyap[0]:.3g}, {lyap[1]:.3g} | |")
        if ref_o is not None:
            lines.append(f"| Table II, {p}: OVM criterion (min, max) | {ref_o[0]:.3g}, {ref_o[1]:.3g} "
                         f"| {ovm[0]:.3g}, {ovm[1]:.3g} | |")
    lines += ["", "Beyond the paper, the default ring's limits by every method (s):", "",
              f"exact periodic {head.exact:.4f}, lifted-map certificate {head.lifted:.2f}, Prop. 2 (LK) "
              f"{head.lk:.2f}, Prop. 1 Lyapunov bound {head.lyapunov:.3e}, simulation {head.simulation:.2f}.",
              "", "## Where and why they differ", ""]
    lines += _reasons(plan, head, t3, sens, van, dly)
    lines += ["", "## Figures", ""]
    captions = {"fig2": "Fig. 2: the uncontrolled ring", "fig3a": "Fig. 3: hold 1.59 s",
                "fig3b": "Fig. 3: hold 2.29 s", "table_iii": "Table III: Cor. 1 designs",
                "fig4a": "Fig. 4(a): one parameter at a time", "fig4b": "Fig. 4(b): joint scenarios (ours, below)",
                "fig5": "Fig. 5: the parts of the Lyapunov bound", "fig6": "Fig. 6: the optimal velocity function",
                "fig7": "Fig. 7: gain profiles", "fig8": "Fig. 8: human errors"}
    for key, caption in captions.items():
        lines += [f"### {caption}", "", f"![{caption}]({figures[key]})", ""]
    lines += ["Fig. 4(b)'s scenarios (the paper's are in an image we do not have; ours follow its text):", "",
              "| scenario | alpha | beta | s_st | s_go |", "|---|---|---|---|---|"]
    lines += [f"| {i} | {sc['alpha']:g} | {sc['beta']:g} | {sc['s_st']:g} | {sc['s_go']:g} |"
              for i, sc in enumerate(studies.JOINT_SCENARIOS, 1) if i in plan.joint]
    lines += ["", "## Wall time", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {k} | {v:.1f} |" for k, v in times.items()]
    lines.append(f"| total | {sum(times.values()):.1f} |")
    return "\n".join(lines) + "\n"


def _reasons(plan, head, t3, sens, van, dly) -> list[str]:
    opts = dict(trajectories=plan.trajectories, horizon=plan.horizon)
    out = [f"* **The Q convention.** With the weights the paper's text writes (Q^(1/2) = diag(gamma)) the "
           f"default ring's exact limit is {head.exact_text_convention:.2f} s; with its code's Q = diag(gamma) it "
           f"is {head.exact:.3f} s, which the paper's 1.66 s matches: its numbers come from the code's convention."]
    gaps = [r for r in t3 if r.certified and math.isfinite(r.exact) and r.exact - r.simulation > 0.05
            and r.simulation < SEARCH_UPPER]
    if gaps:
        worst = max(gaps, key=lambda r: r.exact - r.simulation)
        what = _failures(RingRoad(), np.array([worst.gain]), worst.simulation, opts)
        out.append(f"* **Braking and collisions in Table III.** For Delta_in = {worst.delta_in:g} s "
                   f"({worst.objective}) the linearised loop's exact periodic limit is {worst.exact:.2f} s but the "
                   f"simulation stops at {worst.simulation:.2f} s. {what} The linear analysis models neither "
                   "(the paper: collisions).")
    kmult = sorted((r for r in sens if r.parameter == "k_mult"), key=lambda r: r.value)
    if len(kmult) >= 2:
        peak = max(kmult, key=lambda r: r.simulation)
        capped = [r.value for r in kmult if r.simulation >= SEARCH_UPPER]
        where = (f"reaches the top of the paper's search range ({SEARCH_UPPER:g} s) at k_mult = "
                 + ", ".join(f"{v:g}" for v in capped) if capped
                 else f"peaks at k_mult = {peak.value:g} ({peak.simulation:.2f} s)")
        top = max((r for r in kmult if r.simulation < SEARCH_UPPER), key=lambda r: r.simulation, default=peak)
        text = (f"* **Where the k_mult curve peaks.** The simulated limit {where}; the paper's peaks at 0.2 "
                f"(4.78 s), ours below the cap at {top.value:g} ({top.simulation:.2f} s). The exact periodic "
                f"limit rises as the gain shrinks: " + ", ".join(f"{_fmt(r.exact)} at {r.value:g}" for r in kmult)
                + ".")
        low = kmult[0]
        if low.simulation < SEARCH_UPPER and low.value < top.value:
            ring, K = studies.scenario("k_mult", low.value)
            text += (f" At k_mult = {low.value:g} the simulation gives {low.simulation:.2f} s. "
                     f"{_failures(ring, K, low.simulation, opts)}")
        out.append(text)
    with_delay = [r for r in dly if r.level > 0]
    zero = [r for r in dly if r.level == 0]
    if with_delay and zero:
        first = min(with_delay, key=lambda r: r.level)
        out.append(f"* **A small reaction delay lengthens the hold limit.** The exact periodic limit goes from "
                   f"{_fmt(zero[0].exact)} without delay to {_fmt(first.exact)} at Sigma = {first.level:g} s, "
                   f"and the simulation from {zero[0].simulated:.2f} s to {first.simulated:.2f} s; the paper "
                   f"describes a linear decrease.")
    if len(van) >= 2:
        base = [r for r in van if r.level == 0]
        cliff = [r for r in van if base and r.simulated < 0.5 * base[0].simulated]
        if base and cliff:
            c = min(cliff, key=lambda r: r.level)
            out.append(f"* **The vanishing-error cliff.** The simulated hold limit is {base[0].simulated:.2f} s "
                       f"without error and falls to {c.simulated:.2f} s at d_v = {c.level:g}; Prop. 3's bound "
                       f"is {c.theory:.3g} s there (the paper: a linear decrease up to d_v = 0.07, then the cliff).")
    table2 = studies.table_ii(sens)
    if "s_go" in table2:
        lo, hi = table2["s_go"][0]
        out.append(f"* **Table II's typo.** The paper's s_go row prints 0.56e-3 as the maximum of the Lyapunov "
                   f"bound, below its own minimum 6.88e-4; ours runs from {lo:.3g} to {hi:.3g} s "
                   "(the paper presumably meant 1.56e-3).")
    return out


def _fmt(value: float) -> str:
    """An exact limit with its unit (inf: no loss of stability up to the scan cap)."""
    return f"{value:.3f} s" if math.isfinite(value) else f"none below {studies.SCAN_CAP:g} s"


def _failures(ring, K, limit: float, opts: dict) -> str:
    """What fails one grid step above a simulated limit, in a sentence."""
    hold = round(limit + studies.PAPER_RESOLUTION, 2)
    sim = simulate(ring, K, hold, record_every=None, **opts)
    failed, collided, braking = int((~sim.converged).sum()), int(sim.collided.sum()), int(sim.braking_steps.sum())
    runs = f"At {hold:.2f} s, {failed} of {sim.converged.size} runs fail"
    if collided:
        return f"{runs}, {collided} of them by collision, with {braking} vehicle-steps of emergency braking."
    return (f"{runs}, none by collision ({braking} vehicle-steps of emergency braking): they miss the "
            f"convergence test within the {opts['horizon']:g} s horizon.")
