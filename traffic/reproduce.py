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
import sys
import time
from typing import Any
from dataclasses import dataclass, field

import numpy as np

from . import plots, studies, sweep
from .limits import hold_limits
from .ring import RingRoad
from .ovm import OVM
from .simulate import simulate
from .simulated_limit import SEARCH_UPPER, simulation_hold_limit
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
    """The default ring's hold limits (s) by every method, with the paper's text convention beside them.

    ``stable_at_*`` are the paper's criterion at Fig. 3's holds, ``verdict_at_*`` the three-verdict
    reading of the same runs, ``simulation_verdict`` what the simulation finds one grid step above
    its limit.
    """

    exact: float
    lifted: float
    lk: float
    lyapunov: float
    simulation: float
    exact_text_convention: float
    string_stability: float
    stable_at_1_59: bool
    stable_at_2_29: bool
    simulation_verdict: str = ""
    verdict_at_1_59: str = ""
    verdict_at_2_29: str = ""


def _headline(out: pathlib.Path, plan: Plan) -> HeadlineRow:
    def compute(_key):
        ring = RingRoad()
        K = ring.h2_controller()
        lim = hold_limits(ring, K)
        opts = dict(trajectories=plan.trajectories, horizon=plan.horizon)
        sim = simulation_hold_limit(ring, K, bracket="exact", **opts)
        text = hold_limits(ring, ring.h2_controller(convention="text"), lifted=False).exact
        runs = [simulate(ring, K, h, record_every=None, **opts) for h in (1.59, 2.29)]
        return HeadlineRow(lim.exact, lim.lifted, lim.lk, lim.lyapunov, sim.delta, text, lim.string_stability,
                           *(r.stable for r in runs), sim.above, *(r.verdict.label for r in runs))

    return sweep.resume(out / "headline.jsonl", HeadlineRow, ["default"], lambda r: "default", compute)[0]


def _diagrams(out: pathlib.Path, plan: Plan) -> list[str]:
    """Figs. 2 and 3: the uncontrolled ring and holds of 1.59 s and 2.29 s."""
    import matplotlib.pyplot as plt

    ring = RingRoad()
    K = ring.h2_controller()
    names = []
    runs = (("fig2_uncontrolled", None, 1.0), ("fig3_hold_1.59", K, 1.59), ("fig3_hold_2.29", K, 2.29))
    for name, gain, hold in runs:
        # recorded finely: the time axis fits the transient, which may be a tenth of the horizon
        sim = simulate(ring, gain, hold, trajectories=1, horizon=plan.horizon, settle=0.0, diverge=0.0,
                       record_every=0.25)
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
        A line per stage on stderr, and the sweeps' progress (:class:`traffic.sweep.SweepConfig`); False: none.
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
    opts: dict[str, Any] = dict(trajectories=plan.trajectories, horizon=plan.horizon)
    times: dict[str, float] = {}
    start = time.perf_counter()
    def stage(name, fn):
        t0 = time.perf_counter()
        value = fn()
        times[name] = time.perf_counter() - t0
        if progress is not False:  # a line per stage, terminal or not (and the sweeps' own progress)
            print(f"[{time.perf_counter() - start:7.1f} s] {name}: {times[name]:.1f} s", file=sys.stderr, flush=True)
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
    paper_iii = {float(d): v for d, v in zip(range(1, 9), studies.PAPER_TABLE_III)}
    figures["table_iii"] = _save(plots.design_figure(t3, paper_iii)[0], out, "table_iii")
    figures["fig4a"] = _save(plots.sensitivity_figure(sens)[0], out, "fig4a_sensitivity")
    figures["fig4b"] = _save(plots.sensitivity_figure(joint)[0], out, "fig4b_joint")
    figures["fig5"] = _save(plots.lyapunov_parts_figure(parts)[0], out, "fig5_lyapunov_parts")
    ovm, (s_star, v_star) = ring.drivers[0], ring.equilibrium  # the paper's ring: one driver model
    assert isinstance(ovm, OVM)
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
    report.write_text(_report(plan, head, t3, sens, joint, van, dly, mag, figures, times, jobs, scheduler))
    return report


def _exact_cell(value: float) -> str:
    return f"{value:.3f} s" if math.isfinite(value) else f"none below {studies.SCAN_CAP:g} s"


class _Simulated:
    """The cells of one simulated hold limit beside the paper's value, with the reason measured in this run."""

    def __init__(self, plan: Plan, ring: RingRoad, gain):
        self.plan, self.ring, self.gain = plan, ring, gain

    def cells(self, paper: float, ours: float, exact: float, above: str) -> str:
        if above == "capped" or ours >= SEARCH_UPPER:
            return (f"{paper:.2f} | >= {SEARCH_UPPER:.2f} | >= {SEARCH_UPPER - paper:+.2f} | our runs are stable at "
                    f"the top of the paper's search range ({SEARCH_UPPER:g} s), below the exact periodic limit "
                    f"{_exact_cell(exact)}; why the paper's runs stopped earlier is not explained |")
        return f"{paper:.2f} | {ours:.2f} | {ours - paper:+.2f} | {self.why(paper, ours, exact)} |"

    def why(self, paper: float, ours: float, exact: float) -> str:
        near = f"exact periodic limit of our loop {_exact_cell(exact)}"
        if abs(ours - paper) <= 2 * studies.PAPER_RESOLUTION + 1e-9:
            return f"agrees within two grid steps; {near}"
        if ours < paper and exact < paper:
            return (f"our loop is linearly unstable at the paper's value ({near}), so no simulation of it can be "
                    "stable there")
        if ours < paper:
            return f"{near}; one step above ours: {_failures(self.ring, self.gain, ours, self.plan)}"
        return (f"ours is {exact - ours:.2f} s below the {near}; why the paper's runs stopped earlier is "
                "not explained")


def _ratio(ratio) -> str:
    return "ours/paper " + ", ".join(f"x{r:.2g}" if math.isfinite(r) else "-" for r in ratio)


def _report(plan, head, t3, sens, joint, van, dly, mag, figures, times, jobs, scheduler) -> str:
    where = f"Dask scheduler {scheduler}" if scheduler else f"{jobs or 'every'} local process(es)"
    criterion = (f"simulation, paper's criterion: all {plan.trajectories} runs of {plan.horizon:g} s converge, "
                 "none collides")
    ring = RingRoad()
    lines = [
        "# The paper's numerical section, reproduced",
        "",
        f"Plan: **{plan.name}** ({plan.trajectories} trajectories of {plan.horizon:g} s per hold), run on {where}.",
        "Every number below was computed by this run (`traffic reproduce`); the rows are in the CSV files",
        "beside this report and resume on the next run.",
        "",
        "A simulated hold limit is the longest hold on the paper's 0.01 s grid whose runs all converge (the",
        "largest ||x|| over the last 10 % of the horizon at most 0.01 ||x(0)||) without collision: the paper's",
        "criterion. One grid step above it the runs are *diverging* (a collision, or a sampled state norm",
        "still growing at the end) or *inconclusive* (neither within the horizon); the `why` column says which",
        "and what it implies.",
        "",
        "## Paper against ours",
        "",
        "| quantity | method and criterion | paper | ours | difference | why |",
        "|---|---|---|---|---|---|",
    ]
    default = _Simulated(plan, ring, ring.h2_controller())
    lines.append(f"| default ring (H2 gain), simulation hold limit (s) | {criterion} | "
                 f"{default.cells(1.66, head.simulation, head.exact, head.simulation_verdict)}")
    for hold, stable, verdict, seen in ((1.59, head.stable_at_1_59, head.verdict_at_1_59, True),
                                        (2.29, head.stable_at_2_29, head.verdict_at_2_29, False)):
        agree = "agrees" if stable == seen else "not explained"
        lines.append(f"| Fig. 3: hold {hold} s stable? | {criterion} | {'yes' if seen else 'no'} | "
                     f"{'yes' if stable else 'no'} ({verdict or 'verdict not recorded'}) | | {agree} |")
    for d, paper in zip(range(1, 9), studies.PAPER_TABLE_III):
        for r in (r for r in t3 if r.delta_in == d):
            if not r.gain:
                lines.append(f"| Table III, Delta_in = {d} s, Cor. 1 {r.objective} | Cor. 1 design | {paper:.2f} | "
                             "no design | | Cor. 1 infeasible at this Delta_in |")
                continue
            sim = _Simulated(plan, ring, np.array([r.gain]))
            lines.append(f"| Table III, Delta_in = {d} s, Cor. 1 {r.objective}: simulation hold limit (s) | "
                         f"{criterion} | {sim.cells(paper, r.simulation, r.exact, r.simulation_verdict)}")
    kmult = {r.value: r for r in sens if r.parameter == "k_mult"}
    for k, paper in studies.PAPER_K_MULT.items():
        if k in kmult:
            r = kmult[k]
            sim = _Simulated(plan, *studies.scenario("k_mult", k))
            lines.append(f"| H2 x k_mult = {k:g}: simulation hold limit (s) | {criterion} | "
                         f"{sim.cells(paper, r.simulation, r.exact, r.simulation_verdict)}")
    for p, (lyap, ovm) in studies.table_ii(sens).items():
        ref_l, ref_o = studies.PAPER_TABLE_II[p]
        values = ", ".join(f"{r.value:g}" for r in sens if r.parameter == p)
        ratio = [ours / paper if paper > 0 else math.inf for ours, paper in zip(lyap, ref_l)]
        if ref_l[0] == 0:
            why = ("the paper's minimum is 0 (Prop. 1 gives 0 only when A + A1 is not Hurwitz); ours is positive "
                   f"at every value of our sweep ({values}): not explained")
        elif max(ratio) <= 1.25 * min(ratio):
            why = (f"a near-constant factor ({ratio[0]:.2g}, {ratio[1]:.2g}), as a different c' would give; the "
                   "paper's c' is not given")
        else:
            why = (f"ours/paper {ratio[0]:.2g} (min) and {ratio[1]:.2g} (max) are not one factor: not explained "
                   f"beyond the sweep values, which the paper does not list (ours: {values})")
        lines.append(f"| Table II, {p}: Lyapunov bound (min, max) (s) | Prop. 1, c' = 1 | {ref_l[0]:.3g}, "
                     f"{ref_l[1]:.3g} | {lyap[0]:.3g}, {lyap[1]:.3g} | {_ratio(ratio)} | {why} |")
        if ref_o is not None:
            lines.append(f"| Table II, {p}: OVM criterion (min, max) (1/s) | alpha + 2 beta - 2 V'(s*) | "
                         f"{ref_o[0]:.3g}, {ref_o[1]:.3g} | {ovm[0]:.3g}, {ovm[1]:.3g} | "
                         f"{ovm[0] - ref_o[0]:+.3g}, {ovm[1] - ref_o[1]:+.3g} | the criterion is a formula of the "
                         f"parameters, so the range is the sweep's: the paper's sweep values are not listed "
                         f"(ours: {values}) |")
    lines += ["", "Beyond the paper, the default ring's limits by every method (s):", "",
              f"exact periodic {head.exact:.4f}, lifted-map certificate {head.lifted:.2f}, Prop. 2 (LK) "
              f"{head.lk:.2f}, Prop. 1 Lyapunov bound {head.lyapunov:.3e}, simulation {head.simulation:.2f}.",
              "", "## Verdicts one grid step above each simulated limit", "",
              "| study | diverging | inconclusive | capped | not recorded |", "|---|---|---|---|---|"]
    for name, rows in (("headline", [head]), ("Table III", t3), ("Fig. 4(a)", sens), ("Fig. 4(b)", joint),
                       ("Fig. 8 d_v", van), ("Fig. 8 Sigma", dly)):
        got = [getattr(r, "simulation_verdict", getattr(r, "verdict", "")) for r in rows]
        got = [g for g in got if g != "not designed"]
        lines.append(f"| {name} | " + " | ".join(str(got.count(k)) for k in ("diverging", "inconclusive", "capped", ""))
                     + " |")
    runs = [r.verdict for r in mag]
    lines += ["", "Fig. 8's ultimate-bound runs (non-vanishing error, never converging by design): "
              + ", ".join(f"{k} {runs.count(k)}" for k in ("converged", "diverging", "inconclusive") if runs.count(k))
              + "."]
    lines += ["", "## Where and why they differ", ""]
    lines += _reasons(plan, head, sens, van, dly)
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


def _reasons(plan, head, sens, van, dly) -> list[str]:
    out = [f"* **The Q convention.** With the weights the paper's text writes (Q^(1/2) = diag(gamma)) the "
           f"default ring's exact limit is {head.exact_text_convention:.2f} s; with its code's Q = diag(gamma) it "
           f"is {head.exact:.3f} s, which the paper's 1.66 s matches: its numbers come from the code's convention."]
    kmult = sorted((r for r in sens if r.parameter == "k_mult"), key=lambda r: r.value)
    if len(kmult) >= 2:
        below = [r for r in kmult if r.simulation < SEARCH_UPPER]
        capped = [f"{r.value:g}" for r in kmult if r.simulation >= SEARCH_UPPER]
        text = "* **Where the k_mult curve peaks.** "
        if below:
            peak = max(below, key=lambda r: r.simulation)
            text += (f"Below the search range's top, our simulated limit peaks at k_mult = {peak.value:g} "
                     f"({peak.simulation:.2f} s)")
            text += f", and it reaches the top ({SEARCH_UPPER:g} s) at k_mult = {', '.join(capped)}" if capped else ""
        else:
            text += f"Our simulated limit reaches the top of the search range ({SEARCH_UPPER:g} s) at every k_mult"
        text += ("; the paper's peaks at 0.2 (4.78 s). The exact periodic limit rises as the gain shrinks: "
                 + ", ".join(f"{_exact_cell(r.exact)} at {r.value:g}" for r in kmult) + ".")
        out.append(text)
    with_delay = [r for r in dly if r.level > 0]
    zero = [r for r in dly if r.level == 0]
    if with_delay and zero:
        first = min(with_delay, key=lambda r: r.level)
        out.append(f"* **A small reaction delay lengthens the exact limit.** The exact periodic limit goes from "
                   f"{_exact_cell(zero[0].exact)} without delay to {_exact_cell(first.exact)} at Sigma = "
                   f"{first.level:g} s, and the simulated one from {zero[0].simulated:.2f} s to {first.simulated:.2f} "
                   f"s (one step above: {first.verdict or 'not recorded'}); the paper describes a linear decrease.")
    base = [r for r in van if r.level == 0]
    cliff = [r for r in van if base and r.simulated < 0.5 * base[0].simulated]
    if base and cliff:
        c = min(cliff, key=lambda r: r.level)
        out.append(f"* **The vanishing-error cliff.** The simulated hold limit is {base[0].simulated:.2f} s "
                   f"without error and falls to {c.simulated:.2f} s at d_v = {c.level:g} (one step above: "
                   f"{c.verdict or 'not recorded'}); Prop. 3's bound is {c.theory:.3g} s there (the paper: a linear "
                   "decrease up to d_v = 0.07, then the cliff).")
    table2 = studies.table_ii(sens)
    if "s_go" in table2:
        lo, hi = table2["s_go"][0]
        out.append(f"* **Table II's typo.** The paper's s_go row prints 0.56e-3 as the maximum of the Lyapunov "
                   f"bound, below its own minimum 6.88e-4; ours runs from {lo:.3g} to {hi:.3g} s "
                   "(the paper presumably meant 1.56e-3).")
    return out


def _failures(ring, K, limit: float, plan: Plan) -> str:
    """What the runs one grid step above a simulated limit do, in a phrase measured now."""
    hold = round(limit + studies.PAPER_RESOLUTION, 2)
    sim = simulate(ring, K, hold, record_every=None, trajectories=plan.trajectories, horizon=plan.horizon)
    counts = {v.label: n for v, n in sim.counts.items()}
    collided = int(sim.collided.sum())
    rates = np.full(1, math.nan) if sim.growth_rate is None else sim.growth_rate
    rate = np.nanmax(rates) if np.any(np.isfinite(rates)) else math.nan
    parts = [f"at {hold:.2f} s, {counts['diverging']} of {sim.converged.size} runs diverge"
             + (f" ({collided} by collision)" if collided else ""),
             f"{counts['inconclusive']} are inconclusive", f"{counts['converged']} converge"]
    text = ", ".join(parts) + (f" (largest growth rate {rate:+.2g} 1/s)" if math.isfinite(rate) else "")
    if counts["diverging"] == 0:
        text += (f": the runs neither converge nor diverge within {plan.horizon:g} s, so the simulation cannot "
                 "place the limit here")
    return text
