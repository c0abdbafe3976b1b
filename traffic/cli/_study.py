"""traffic study: the paper's studies and the project's own, as resumable tables and figures.

Each study is one entry of :data:`STUDIES`: its help, its own options and the
function that runs it, prints its table and draws its figure. Adding a study
is its module (rows and checkpoints, in ``traffic/``) and one entry here.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Callable

from matplotlib.figure import Figure

from sampledata.errors import InvalidValueError

from .. import studies, sweep
from ..as_they_are import ACTION_STEPS, action_step_study
from ..design import PAPER_DESIGN_LIMITS, design_study
from ..hold_designs import FAMILIES, hold_designs
from ..mixed_study import COUNTS, drivers_study, penetration_study
from ..ovm import OVM
from ..ring import RingRoad
from ..road import Road
from ..studies import SENSITIVITY_SWEEPS
from ..safety_study import safety_study
from ..sumo_study import FRACTIONS, sumo_study
from ..timing_study import jitter_study, timing_study
from ..waves import wave_study
from ._common import (_ABOVE, _Formatter, _default, _figures, _is_default, _pair, _paper, _positions, _progress,
                      _road, _sim, _where, count, nonnegative, positive, refuse_unused, renamed)


def _num(value: float, spec: str) -> str:
    """A table cell: a number as `spec` formats it, or "-" where the study left it out (nan)."""
    if value != value:
        width = spec.split(".")[0]
        return "-".rjust(int(width)) if width.isdigit() else "-"
    return format(value, spec)


@dataclass(frozen=True)
class Study:
    """One study of ``traffic study``.

    Attributes
    ----------
    help : str
        Its line in ``traffic study --help``.
    run : callable
        ``run(args, road, out, opts, plots) -> Figure``: computes the rows
        (resumable under `out`), prints the table and draws the figure.
    arguments : callable, optional
        ``arguments(parser)`` adds the study's own options.
    road : str, optional
        The road the study is about whatever ``--road`` says (``"open"``).
    unused : tuple of str
        The shared options it does not use: given a value, they are refused
        before any work (an option accepted and ignored misleads).
    check : callable, optional
        ``check(args)`` raises on a bad value of its own options, before the
        output directory is made.
    """

    help: str
    run: Callable[[argparse.Namespace, Road, pathlib.Path, dict[str, Any], ModuleType], Figure]
    arguments: Callable[[argparse.ArgumentParser], None] | None = None
    road: str | None = None
    unused: tuple[str, ...] = ()
    check: Callable[[argparse.Namespace], None] | None = None


def _table_iii_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--deltas", type=positive, nargs="+", default=list(_default(studies.table_iii, "deltas")),
                        help="design holds Delta_in (s)")
    parser.add_argument("--objectives", nargs="+", choices=("feasibility", "max_margin"),
                        default=list(_default(studies.table_iii, "objectives")),
                        help="Cor. 1 objectives: any feasible gain, or the largest margin")


def _table_iii(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
               plots: ModuleType) -> Figure:
    rows = studies.table_iii(road, args.deltas, args.objectives, checkpoint=out / "table_iii.jsonl", **opts)
    paper = dict(zip(range(1, 9), studies.PAPER_TABLE_III)) if _is_default(args) else {}
    best = max(rows, key=lambda r: r.simulation)
    print(f"{sum(r.certified for r in rows)} of {len(rows)} Cor. 1 designs are certified for every hold up to the "
          f"Delta_in they were designed for; the longest simulated limit is {_sim(best.simulation)} s "
          f"(Delta_in {best.delta_in:g} s, {best.objective}).")
    print("Delta_in  objective    certified  simulation  above         exact periodic  paper")
    for r in rows:
        print(f"{r.delta_in:8g}  {r.objective:11s}  {str(r.certified):9s}  {_sim(r.simulation):>10s}  "
              f"{r.simulation_verdict:12s}  {r.exact:14.3f}  {_paper(paper, r.delta_in)}")
    print(_ABOVE)
    return plots.design_figure(rows, paper or None)[0]


def _sensitivity_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--parameter", nargs="+", choices=list(SENSITIVITY_SWEEPS), default=list(SENSITIVITY_SWEEPS),
                        help="parameters to sweep (default: all ten)")
    parser.add_argument("--values", type=float, nargs="+",
                        help="sweep values, in the parameter's unit (one parameter only; default: its paper sweep)")


def _sensitivity(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
                 plots: ModuleType) -> Figure:
    if not isinstance(road, RingRoad):
        raise InvalidValueError("the sensitivity study varies the ring's parameters: it needs --road ring")
    if args.values is not None and len(args.parameter) != 1:
        raise InvalidValueError("--values needs exactly one --parameter")
    if args.parameter == list(SENSITIVITY_SWEEPS) and not isinstance(road.drivers[0], OVM):
        args.parameter = [p for p in args.parameter if p not in studies.OVM_PARAMETERS]  # the paper's OVM's
    for p in args.parameter:
        studies.check_parameter(p, road)
    rows = sum((studies.sensitivity(p, args.values, road, checkpoint=out / "sensitivity.jsonl", **opts)
                for p in args.parameter), ())
    paper = studies.PAPER_K_MULT if _is_default(args) else {}
    print(_sensitivity_answer(rows))
    print("parameter  value     simulation  above         exact periodic  LK (Prop. 2)  Lyapunov (Prop. 1)  "
          "string crit.   paper")
    for r in rows:
        exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none <= 100"
        quoted = _paper(paper, r.value) if r.parameter == "k_mult" else "-"
        print(f"{r.parameter:9s}  {r.value:8g}  {_sim(r.simulation):>10s}  {r.simulation_verdict:12s}  "
              f"{exact:>14s}  {r.lk:12.2f}  {r.lyapunov:18.3e}  {r.string_stability:13.4f}  {quoted}")
    print(_ABOVE)
    print("(>= 10: stable at the top of the paper's search range; exact 'none <= 100': no loss of "
          "stability up to 100 s, so the LK search stops there)")
    print(f"Table II (min, max over each sweep): Lyapunov bound (s) | string criterion, {road.string_criterion}; the "
          "paper's in brackets")
    for p, (lyap, ovm) in studies.table_ii(rows).items():
        ref_l, ref_o = studies.PAPER_TABLE_II[p] if paper else (None, None)
        print(f"  {p:9s}  ({lyap[0]:.3g}, {lyap[1]:.3g}) [{_pair(ref_l)}] | "
              f"({ovm[0]:.3g}, {ovm[1]:.3g}) [{_pair(ref_o)}]")
    return plots.sensitivity_figure(rows)[0]


def _sensitivity_answer(rows) -> str:
    """Which parameter lengthens the exact periodic limit most over its sweep, and which shortens it most."""
    change = {}
    for p in dict.fromkeys(r.parameter for r in rows):
        mine = sorted((r for r in rows if r.parameter == p and math.isfinite(r.exact)), key=lambda r: r.value)
        if len(mine) > 1:
            change[p] = (mine[0], mine[-1])
    if not change:
        return "No sweep has two points with a finite exact periodic limit."
    up = max(change, key=lambda p: change[p][1].exact - change[p][0].exact)
    down = min(change, key=lambda p: change[p][1].exact - change[p][0].exact)
    a, b = change[up]
    c, d = change[down]
    return (f"The exact periodic hold limit grows most with {up} ({a.exact:.3f} s at {a.value:g} to {b.exact:.3f} s "
            f"at {b.value:g}) and falls most with {down} ({c.exact:.3f} s at {c.value:g} to {d.exact:.3f} s at "
            f"{d.value:g}).")


def _design(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
            plots: ModuleType) -> Figure:
    rows = design_study(road, checkpoint=out / "design.jsonl", **opts)
    best = max(rows, key=lambda r: r.certified)
    print(f"The longest hold certified by Prop. 2 is {best.certified:.2f} s, by {best.family} at {best.parameter:g} "
          f"(held cost {best.cost:.4g} there).")
    print("family               parameter  exact periodic  certified (P2)  simulation  above         "
          "held cost  |K|")
    for r in rows:
        exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none <= 100"
        print(f"{r.family:20s} {r.parameter:9g}  {exact:>14s}  {r.certified:14.2f}  {_sim(r.simulation):>10s}  "
              f"{r.simulation_verdict:12s}  {r.cost:9.4g}  {r.gain_norm:.3g}")
    print(_ABOVE)
    print("paper (simulation): " + ", ".join(f"{k} {v} s" for k, v in PAPER_DESIGN_LIMITS.items()))
    return plots.design_front_figure(rows, PAPER_DESIGN_LIMITS)[0]


def _designs_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--holds", type=positive, nargs="+", default=list(_default(hold_designs, "holds")),
                        help="holds designed for (s)")
    parser.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES), help="design families")
    parser.add_argument("--no-simulation", action="store_true", help="skip the simulated hold limits")


def _designs(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
             plots: ModuleType) -> Figure:
    rows = hold_designs(road, args.holds, args.families, simulate=not args.no_simulation,
                        checkpoint=out / "designs.jsonl", **opts)
    cheapest = []
    for hold in sorted({r.hold for r in rows}):
        mine = [r for r in rows if r.hold == hold and math.isfinite(r.guaranteed_cost)]
        if mine:
            best = min(mine, key=lambda r: r.guaranteed_cost)
            cheapest.append(f"{hold:g} s {best.family} ({best.guaranteed_cost:.4g})")
    print("The least cost guaranteed for every hold pattern up to each hold: " + (", ".join(cheapest) or "none") + ".")
    print("hold  family              certified  exact    simulation  held cost  guaranteed  design (s)")
    for r in rows:
        exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none<=100"
        print(f"{r.hold:4g}  {r.family:18s}  {r.certified:9.2f}  {exact:>7s}  {_sim(r.simulation):>10s}  "
              f"{r.cost:9.4g}  {r.guaranteed_cost:10.4g}  {r.seconds:9.1f}")
    print("(certified: the lifted limit, every hold pattern up to it; held cost at the periodic hold; guaranteed: "
          "the verified bound over every hold pattern up to the hold, inf where the gain is not certified)")
    return plots.hold_designs_figure(rows)[0]


def _open_road_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--holds", type=positive, nargs="+", default=list(_default(wave_study, "holds")),
                        help="holds (s)")
    parser.add_argument("--positions", type=count, nargs="+", help="guided positions (default: 1, n / 2, n)")


def _open_road(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
               plots: ModuleType) -> Figure:
    rows = wave_study(road, args.positions, args.holds, horizon=args.horizon, checkpoint=out / "open_road.jsonl")
    free = [r for r in rows if r.position == 0]
    guided = [r for r in rows if r.position and math.isfinite(r.l2)]
    if free and guided:
        best = min(guided, key=lambda r: r.l2)
        print(f"Without guidance the head's dip reaches the tail {free[0].l2:.3g} times as large (L2 ratio); the "
              f"least ratio guided is {best.l2:.3g}, guiding vehicle {best.position} with a {best.hold:g} s hold.")
    print(f"open road, n={road.n} at {road.equilibrium[0]:g} m: the head brakes; amplification at the tail")
    print("guided  hold   peak ratio  L2 ratio  Prop. 4 level  exact periodic")
    for r in rows:
        who = "none" if r.position == 0 else str(r.position)
        print(f"{who:>6s}  {r.hold:5.2f}  {r.peak:10.3f}  {r.l2:8.3f}  {r.level:13.3f}  {r.exact:14.3f}")
    print("(guided none: the platoon without guidance; level inf: Prop. 4 certifies no level at that hold)")
    return plots.wave_figure(rows)[0]


def _human_error_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--d-nv", type=nonnegative, nargs="+",
                        default=list(_default(studies.magnitude_error_study, "levels")),
                        help="non-vanishing magnitude errors d_nv (m/s^2)")
    parser.add_argument("--d-v", type=nonnegative, nargs="+",
                        default=list(_default(studies.vanishing_error_study, "levels")),
                        help="vanishing magnitude errors d_v (1/s^2, times ||x||)")
    parser.add_argument("--reaction-delay", "--sigma", type=nonnegative, nargs="+", dest="reaction_delay",
                        default=list(_default(studies.reaction_delay_study, "levels")),
                        help="reaction delays Sigma (s)")
    parser.add_argument("--hold", type=positive, default=_default(studies.magnitude_error_study, "hold"),
                        help="hold of the ultimate-bound runs (s)")


def _human_error(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
                 plots: ModuleType) -> Figure:
    mag = studies.magnitude_error_study(road, args.d_nv, args.hold, checkpoint=out / "magnitude.jsonl", **opts)
    van = studies.vanishing_error_study(road, args.d_v, checkpoint=out / "vanishing.jsonl", **opts)
    dly = studies.reaction_delay_study(road, args.reaction_delay, checkpoint=out / "reaction_delay.jsonl", **opts)
    if dly:
        first, last = dly[0], dly[-1]
        print(f"The simulated hold limit goes from {_sim(first.simulated)} s without delay to {_sim(last.simulated)} s "
              f"at a reaction delay of {last.level:g} s; the magnitude errors' rows follow.")
    for title, rows, what in (("non-vanishing error d_nv", mag, "ultimate bound"),
                              ("vanishing error d_v", van, "hold limit (s)"),
                              ("reaction delay Sigma (s)", dly, "hold limit (s)")):
        verdict = "verdict of the runs" if rows is mag else "above the limit"
        print(f"{title}: level, simulated {what}, {verdict}, Lyapunov theory, exact periodic, LK certificate")
        for r in rows:
            print(f"  {r.level:6g}  {_num(r.simulated, '10.4g')}  {r.verdict or '-':12s}  {_num(r.theory, '10.4g')}  "
                  f"{_num(r.exact, '10.4g')}  {_num(r.lk, '10.4g')}")
    print(_ABOVE)
    return plots.human_error_figure(mag, van, dly)[0]


def _timing_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--means", type=positive, nargs="+", default=list(_default(timing_study, "means")),
                        help="mean holds (s)")
    parser.add_argument("--spreads", type=nonnegative, nargs="+", default=list(_default(timing_study, "spreads")),
                        help="spreads w of uniform holds on [(1 - w) a, a]")
    parser.add_argument("--jitter-delays", type=nonnegative, nargs="*", default=list(_default(jitter_study, "delays")),
                        help="shortest reaction delays L of the jitter margin J(L) (none: skip it)")
    parser.add_argument("--jitter-period", type=positive, default=_default(jitter_study, "period"),
                        help="sampling period of the jitter margin (s)")


def _timing_check(args: argparse.Namespace) -> None:
    if any(not 0 < w <= 1 for w in args.spreads):
        raise InvalidValueError(f"--spreads must be in (0, 1]; got {args.spreads}")


def _timing(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
            plots: ModuleType) -> Figure:
    limits, rows = timing_study(road, args.means, args.spreads, checkpoint=out / "timing", **opts)
    jitter = jitter_study(road, args.jitter_delays, period=args.jitter_period,
                          checkpoint=out / "timing.jitter.jsonl") if args.jitter_delays else ()
    lim = {(r.family, r.spread): r.limit for r in limits}
    forms = [f"{lim[('uniform', w)]:.3f} s (uniform, spread {w:g})" for f, w in lim if f == "uniform"]
    forms += [f"{lim[('exponential', 0.0)]:.3f} s (exponential)"] if ("exponential", 0.0) in lim else []
    print(f"Every pattern of holds is certified up to {lim.get(('certified', 0.0), math.nan):.2f} s; random holds "
          f"stay mean-square stable up to a mean hold of " + ", ".join(forms) + ".")
    print("limits (s): " + ", ".join(
        f"{r.family}{f' w={r.spread:g}' if r.family == 'uniform' else ''} {r.limit:.3f}"
        + (f" (almost sure {r.almost_sure:.3f})" if r.family in ("uniform", "exponential") else "")
        for r in limits))
    print("(certified: every pattern of holds up to it; periodic: one hold repeated; uniform and exponential: "
          "the mean hold where mean-square stability is lost, and in brackets the mean hold up to which "
          "almost-sure stability is certified)")
    print("family       spread  mean hold  ms radius  expected cost  converged  collided")
    for r in rows:
        print(f"{r.family:11s}  {r.spread:6g}  {r.mean:9.3g}  {r.radius:9.4f}  {r.cost:13.4g}  "
              f"{r.converged:4d}/{r.runs:<4d}  {r.collided:8d}")
    if jitter:
        print(f"jitter margin at a period of {args.jitter_period:g} s (every delay in [L, L + J]):")
        print("    L (s)  lifted J  Kao-Lincoln J  exact bound  seconds")
        for j in jitter:
            print(f"  {j.delay:7g}  {j.lifted:8.4f}  {j.frequency:13.4f}  {j.upper:11.4f}  {j.seconds:7.1f}")
    return plots.timing_figure(limits, rows, jitter)[0]


def _penetration_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--counts", type=count, nargs="+", default=list(COUNTS),
                        help="numbers of evenly spaced guided vehicles")
    parser.add_argument("--guided-sets", "--positions", dest="positions", type=_positions, nargs="+",
                        metavar="I,J,...", action=renamed("--positions", "--guided-sets", "--positions is one guided "
                                                          "position per row in the other studies"),
                        help="the guided vehicles of each row instead of --counts (for the open road)")
    parser.add_argument("--no-staggered", action="store_true", help="synchronous instructions only")
    parser.add_argument("--no-prop2", action="store_true", help="skip Prop. 2 (its LMIs grow with the inputs)")


def _penetration(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
                 plots: ModuleType) -> Figure:
    rows = penetration_study(road, args.counts, positions=args.positions, staggered=not args.no_staggered,
                             prop2=not args.no_prop2, checkpoint=out / "penetration.jsonl", **opts)
    sync = sorted((r for r in rows if r.timing == "synchronous"), key=lambda r: r.count)
    if sync:
        def who(k: int) -> str:
            return f"{k} guided vehicle" + ("" if k == 1 else "s")

        print(f"Every pattern of holds is certified up to {sync[0].certified:.2f} s with {who(sync[0].count)} and "
              f"up to {sync[-1].certified:.2f} s with {who(sync[-1].count)} (synchronous instructions).")
    print("guided              timing       exact   certified  Prop. 2  simulated  seconds")
    for r in rows:
        print(f"{r.guided:18s}  {r.timing:11s}  {r.exact:6.3f}  {r.certified:9.2f}  {_num(r.prop2, '7.2f')}  "
              f"{_sim(r.simulated):>9s}  {r.seconds:7.1f}")
    print("(staggered: the period at which each guided driver is refreshed, driver i at i / count of it; "
          "certified: every cycle in that order with consecutive updates between half and one period / count "
          "apart)")
    return plots.penetration_figure(rows)[0]


def _drivers_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spreads", type=nonnegative, nargs="+", default=list(_default(drivers_study, "spreads")),
                        help="relative spreads of the drivers' parameters")
    parser.add_argument("--populations", type=count, default=_default(drivers_study, "populations"),
                        help="random populations per spread")
    parser.add_argument("--robust", type=count, help="populations covered by the common certificate (default: all)")


def _drivers(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
             plots: ModuleType) -> Figure:
    rows, robust = drivers_study(road, args.spreads, populations=args.populations, robust=args.robust,
                                 checkpoint=out / "drivers")
    worst = min(rows, key=lambda r: r.lifted) if rows else None
    if worst is not None:
        print(f"Every population drawn is certified for every hold pattern up to at least {worst.lifted:.2f} s "
              f"(the least, at a spread of {worst.spread:g})"
              + (f"; one certificate covers each spread's populations up to {min(c.robust for c in robust):.2f} s"
                 if robust else "") + ".")
    print("spread  population  exact   lifted")
    for r in rows:
        print(f"{r.spread:6g}  {r.population:10d}  {r.exact:6.3f}  {r.lifted:6.2f}")
    for c in robust:
        print(f"spread {c.spread:g}: one certificate for {c.populations} populations up to {c.robust:.2f} s "
              f"(least exact limit {c.least_exact:.3f} s; {c.seconds:.0f} s)")
    return plots.drivers_figure(rows, robust)[0]


def _safety_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--holds", type=positive, nargs="+", default=list(_default(safety_study, "holds")),
                        help="longest holds (s)")
    parser.add_argument("--positions", type=count, nargs="+",
                        help="guided positions on the open road (default: 1, n / 2, n)")



def _safety(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
            plots: ModuleType) -> Figure:
    ring, open_road = (_road(argparse.Namespace(**{**vars(args), "road": kind})) for kind in ("ring", "open"))
    rings, opens = safety_study(args.holds, args.positions, ring=ring, open_road=open_road,  # type: ignore[arg-type]
                                checkpoint=out / "safety", **opts)
    if rings:
        print(f"On the ring, starts within {min(r.paper_scale for r in rings):.3g} times the paper's perturbation "
              f"are certified collision-free for every hold pattern up to {max(r.delta for r in rings):g} s"
              + (f"; on the open road the head may brake by at least {min(o.depth for o in opens):.3g} m/s"
                 if opens else "") + " (linearised loop; the nonlinear OVM's columns follow).")
    print("ring: the paper's perturbation (7.5 m, 4.5 m/s) scaled, every hold pattern up to delta, "
          "no collision and no emergency brake")
    print("delta  linear   nonlinear  binding      simulated unsafe  collision  seconds")
    for r in rings:
        print(f"{r.delta:5g}  {r.paper_scale:7.4f}  {r.nonlinear_scale:9.5f}  {r.binding:11s}  "
              f"{r.unsafe_scale:16.3f}  {r.collision_scale:9.3f}  {r.seconds:7.1f}")
    print("open road: head braking depth (m/s) from equilibrium, every hold pattern up to delta")
    print("guided  delta  linear   nonlinear  simulated unsafe  collision  seconds")
    for o in opens:
        print(f"{o.guided:6d}  {o.delta:5g}  {o.depth:7.4f}  {o.nonlinear_depth:9.5f}  {o.unsafe_depth:16.3f}  "
              f"{o.collision_depth:9.3f}  {o.seconds:7.1f}")
    print("(simulated unsafe: the least size at which a run braked or collided, collision: collided with the "
          "brake acting; random starts with the periodic hold and holds chosen to push towards a face; inf: none "
          "up to the paper's perturbation, or to a stop)")
    return plots.safety_figure(rings, opens)[0]


def _sumo_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fractions", type=nonnegative, nargs="+", default=list(FRACTIONS),
                        help="holds as fractions of the exact periodic limit (0: no guidance)")


def _sumo(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
          plots: ModuleType) -> Figure:
    name = args.preset or f"ring of {road.n}"
    limits, runs, agreed = sumo_study({name: road}, args.fractions, checkpoint=out / "sumo.jsonl", **opts)
    lim = limits[0]
    verdicts = {(r.engine, r.fraction): r for r in runs}
    same = sum(verdicts[("numba", f)].verdict == verdicts[("sumo", f)].verdict for f in args.fractions)
    print(f"On the {name} ring SUMO's IDM drivers and ours give the same verdict at {same} of "
          f"{len(args.fractions)} holds; the exact periodic limit is {lim.exact:.3f} s and every pattern up to "
          f"{lim.lifted:.2f} s is certified.")
    print(f"limits: exact {lim.exact:.4f} s, lifted {lim.lifted:.2f} s, Prop. 2 {lim.lk:.2f} s, string criterion "
          f"{lim.string_stability:+.4f} {road.string_criterion}")
    print("hold (s)   x exact  engine  verdict       converged  speed spread (m/s)  growth (1/s)  seconds")
    for r in sorted(runs, key=lambda r: (r.fraction, r.engine)):
        hold = "none" if r.fraction == 0 else f"{r.hold:.2f}"
        print(f"{hold:9s}  {r.fraction:7.2f}  {r.engine:6s}  {r.verdict:12s}  {r.converged:3d} of "
              f"{r.trajectories:<3d}  {_num(r.speed_spread, '.3g'):>18s}  {_num(r.growth_rate, '+.3g'):>12s}  "
              f"{r.seconds:7.1f}")
    for a in agreed:
        print(f"one start without guidance, first {a.horizon:g} s: the simulators' velocities differ by at most "
              f"{a.max_dv:.3g} m/s, positions by {a.max_dp:.3g} m (SUMO's step 0.1 s and its update "
              "x += v(t+dt) dt, ours Euler at 0.01 s)")
    return plots.sumo_figure(limits, runs)[0]


def _sumo_check(args: argparse.Namespace) -> None:
    if args.model != "idm":
        raise InvalidValueError("study sumo runs SUMO's IDM drivers: give --preset sugiyama, --preset stern or "
                                "--model idm")


def _as_they_are_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=positive, nargs="+", default=list(ACTION_STEPS),
                        help="the human drivers' action steps (s), multiples of 0.1")
    parser.add_argument("--quanta", type=positive, nargs="+", default=[0.25, 0.5, 1.0],
                        help="quanta of the rounded instructions (m/s^2)")
    parser.add_argument("--no-sumo", action="store_true", help="our simulator only")


def _as_they_are(args: argparse.Namespace, road: Road, out: pathlib.Path, opts: dict[str, Any],
                 plots: ModuleType) -> Figure:
    if not isinstance(road, RingRoad):
        raise InvalidValueError("study as-they-are runs a ring (--road ring)")
    steps, quanta, bounds = action_step_study(road, steps=args.steps, quanta=args.quanta,
                                              trajectories=args.trajectories, sumo=not args.no_sumo,
                                              checkpoint=out / "as_they_are.jsonl")
    certified = [r for r in steps if r.certified > 0]
    print(f"Drivers who decide every T s: a hold is certified for every pattern and clock offset up to T = "
          f"{max(r.action_step for r in certified):g} s" if certified else
          "Drivers who decide every T s: no hold is certified at any action step of the study", end="")
    print("; rounded instructions end in a certified band; saturated ones converge from a box never saturated.")
    print("T (s)   exact (s)  certified (s)  run at (s)  ours          SUMO")
    for r in steps:
        run = "-" if math.isnan(r.hold) else f"{r.hold:.2f}"
        print(f"{r.action_step:5.2f}  {r.exact:9.2f}  {r.certified:13.2f}  {run:>10s}  {r.ours:12s}  {r.sumo}")
    print("Q (m/s^2)  band dv (m/s)  periodic dv  runs' worst dv")
    for q in quanta:
        print(f"{q.quantum:9.3g}  {q.dv:13.3g}  {q.periodic_dv:11.3g}  {q.run_dv:14.3g}")
    print("bounds (m/s^2)  box x paper's  corners converged")
    for b in bounds:
        print(f"[{b.lo:g}, {b.hi:g}]{'':6s}  {b.scale:13.4g}  {b.converged} of {b.trajectories}")
    return plots.as_they_are_figure(steps, quanta, bounds)[0]


#: Every study: ``traffic study NAME`` runs ``STUDIES[NAME]``; its figure is ``NAME.png`` (``-`` as ``_``).
STUDIES: dict[str, Study] = {
    "table-iii": Study(
        "Cor. 1 designs (Table III)",
        _table_iii, arguments=_table_iii_arguments),
    "sensitivity": Study(
        "one parameter at a time (Fig. 4, Table II)",
        _sensitivity, arguments=_sensitivity_arguments),
    "design": Study(
        "H2 x k_mult, Cor. 1 and lqrd designs: hold limits and held cost (the front)",
        _design),
    "designs": Study(
        "H2, Cor. 1, lqrd and lifted guaranteed-cost designs for each hold (Table III redone)",
        _designs, arguments=_designs_arguments),
    "open-road": Study(
        "wave amplification behind a braking head versus hold and guided position",
        _open_road, arguments=_open_road_arguments, road="open", unused=("trajectories", "seed", "guided")),
    "human-error": Study(
        "magnitude error and delay (Fig. 8)",
        _human_error, arguments=_human_error_arguments),
    "timing": Study(
        "random holds: mean-square limits, expected cost, simulations (drivers at random moments)",
        _timing, arguments=_timing_arguments, check=_timing_check),
    "penetration": Study(
        "hold limits against the number of guided vehicles, synchronous and staggered",
        _penetration, arguments=_penetration_arguments, unused=("guided",)),
    "drivers": Study(
        "hold limits of random populations of drivers, and one certificate for them all",
        _drivers, arguments=_drivers_arguments, unused=("trajectories", "seed", "horizon")),
    "safety": Study(
        "certified collision-free perturbations (ring) and braking depths (open road) against the hold, "
        "beside the simulated unsafe ones",
        _safety, arguments=_safety_arguments),
    "as-they-are": Study(
        "drivers as they are: holds against the drivers' action step, rounded instructions' bands, saturated "
        "instructions' boxes, beside our simulator and SUMO (IDM drivers)",
        _as_they_are, arguments=_as_they_are_arguments, check=_sumo_check, unused=("horizon",)),
    "sumo": Study(
        "Eclipse SUMO beside our simulator and the limits: verdicts and speed spreads at holds around the exact "
        "limit (IDM drivers; pip install '.[sumo]')",
        _sumo, arguments=_sumo_arguments, check=_sumo_check),
}


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    sp = command("study", help="the paper's studies: tables, resumable, and figures")
    which = sp.add_subparsers(dest="study", required=True, metavar="STUDY")
    for name, entry in STUDIES.items():
        parser = which.add_parser(name, formatter_class=_Formatter, parents=[scenario, study], help=entry.help,
                                  allow_abbrev=False)
        if entry.arguments is not None:
            entry.arguments(parser)


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    with sweep.config(args.jobs, args.scheduler, progress=not args.quiet):
        return _run_study(args)


def _run_study(args) -> int:
    _figures()
    from .. import plots

    entry = STUDIES[args.study]
    refuse_unused(args, entry.unused, f"study {args.study}")
    if entry.check is not None:
        entry.check(args)
    if entry.road is not None:
        args.road = entry.road
    road = _road(args)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    opts = dict(trajectories=args.trajectories, seed=args.seed, horizon=args.horizon)
    t0 = _progress(f"study {args.study} on the {_where(road)}; rows resume from {out}/", args.quiet)
    fig = entry.run(args, road, out, opts, plots)
    name = args.study.replace("-", "_")
    fig.savefig(out / f"{name}.png", dpi=120)
    print(f"figure written to {out / (name + '.png')}")
    _progress(f"study {args.study}: {time.perf_counter() - t0:.1f} s", args.quiet)
    return 0
