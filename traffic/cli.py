"""The traffic command: hold limits of a guided OVM ring or open road, its diagrams, and the paper's studies."""

from __future__ import annotations

import argparse
import inspect
import json
import math
import pathlib
import sys
import time
import warnings
from typing import Sequence

import numpy as np

import sampledata as sd
from sampledata.errors import InvalidValueError

from . import studies, sweep
from .design import PAPER_DESIGN_LIMITS, design_for_hold, design_study
from .hold_designs import FAMILIES, hold_designs
from .limits import hold_limits
from .ovm import OVM
from .open_road import OpenRoad
from .ring import RingRoad
from .road import Road
from ._blocks import GUIDANCE
from .simulate import PAPER_PERTURBATION, SEARCH_UPPER, HeadBrake, simulate, simulation_hold_limit, wave_amplification
from .drivers import random_drivers
from .mixed_study import COUNTS, drivers_study, penetration_study, staggered_limits
from .timing_study import hold_distribution, jitter_study, mean_square_limit, timing_study
from .waves import wave_study
from .studies import SENSITIVITY_SWEEPS

__all__ = ["main"]


def _default(func, name: str):
    """A keyword's default in the library, so that the command never restates it."""
    return inspect.signature(func).parameters[name].default


#: Help of the OVM's and the H2 controller's parameters (the paper's Table I), with their units.
_PARAMETER_HELP = {
    "alpha": "OVM sensitivity to the optimal velocity, alpha (1/s)",
    "beta": "OVM sensitivity to the leader's velocity, beta (1/s)",
    "s_st": "spacing below which the optimal velocity is 0, s_st (m)",
    "s_go": "spacing above which the optimal velocity is v_max, s_go (m)",
    "v_max": "largest optimal velocity, v_max (m/s)",
    "gamma_s": "H2 weight on the spacing errors, gamma_s (1/m)",
    "gamma_v": "H2 weight on the velocity errors, gamma_v (s/m)",
    "gamma_u": "H2 weight on the instruction, gamma_u (s^2/m)",
    "k_mult": "factor on the H2 gain, k_mult (1: the H2 gain itself)",
}


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default (flags and required options excepted)."""

    def _get_help_string(self, action):
        if action.required or isinstance(action.default, bool) or action.default is None:
            return action.help
        return super()._get_help_string(action)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="traffic", description=__doc__, formatter_class=_Formatter)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    scenario = argparse.ArgumentParser(add_help=False)
    d = OVM()
    g = scenario.add_argument_group("scenario (defaults: the paper's Table I)")
    g.add_argument("--road", choices=("ring", "open"), default="ring",
                   help="the ring, or an open road behind a head vehicle (spacing L / n)")
    g.add_argument("--n", type=int, default=_default(RingRoad, "n"), help="vehicles on the road")
    g.add_argument("--length", type=float, default=_default(RingRoad, "length"),
                   help="ring circumference L (m); on the open road the spacing is L / n")
    g.add_argument("--guided", type=_positions, default=str(_default(OpenRoad, "guided")), metavar="I,J,...",
                   help="the guided vehicles' positions, comma-separated (1: on the open road, behind the head)")
    g.add_argument("--driver-spread", type=float, default=0.0,
                   help="drivers who differ: each OVM parameter of each driver uniform within this relative spread "
                        "of the one given (a population drawn with --seed)")
    for name in ("alpha", "beta", "s_st", "s_go", "v_max"):
        g.add_argument("--" + name.replace("_", "-"), type=float, default=getattr(d, name), dest=name,
                       help=_PARAMETER_HELP[name])
    g.add_argument("--guidance", choices=GUIDANCE, default=_default(RingRoad, "guidance"),
                   help="what the instruction sets: the acceleration, or a velocity the driver tracks")
    g.add_argument("--trajectories", type=int, default=_default(simulate, "trajectories"),
                   help="simulated runs per hold, each from its own random initial perturbation")
    g.add_argument("--seed", type=int, default=_default(simulate, "seed"),
                   help="seed of the random initial perturbations (and of the drivers, with --driver-spread)")
    control = argparse.ArgumentParser(add_help=False)
    c = control.add_argument_group("H2 controller")
    h2 = RingRoad.h2_controller
    for name in ("gamma_s", "gamma_v", "gamma_u", "k_mult"):
        c.add_argument("--" + name.replace("_", "-"), type=float, default=_default(h2, name), dest=name,
                       help=_PARAMETER_HELP[name])
    c.add_argument("--convention", choices=("code", "text"), default=_default(h2, "convention"),
                   help="H2 weights: 'code' Q = diag(gamma) (reproduces the paper), 'text' Q^(1/2) = diag(gamma)")

    def command(name, **kw):
        return sub.add_parser(name, formatter_class=_Formatter, **kw)

    hl = command("hold-limit", parents=[scenario, control], help="hold limits by every method")
    hl.add_argument("--resolution", type=float, default=_default(hold_limits, "resolution"),
                    help="grid of the certified and simulated limits (s)")
    hl.add_argument("--no-simulation", action="store_true", help="skip the nonlinear simulation search")
    hl.add_argument("--json", action="store_true", help="print one JSON object")
    hl.add_argument("--holds", choices=("uniform", "exponential"),
                    help="random independent holds: also the mean-square limit and the expected cost")
    hl.add_argument("--spread", type=float, default=1.0,
                    help="uniform holds on [(1 - spread) a, a] (default 1: on [0, a])")
    hl.add_argument("--mean-hold", type=float,
                    help="mean hold of the expected cost (default: the certified hold)")
    hl.add_argument("--no-lifted", action="store_true",
                    help="skip the lifted-map certificate (tighter than Prop. 2; seconds for 20 vehicles)")
    hl.add_argument("--staggered", action="store_true",
                    help="also each guided driver's instruction at its own phase of the period (i / count)")

    dg = command("design", parents=[scenario], help="the cheapest gain certified for every hold up to --hold")
    dg.add_argument("--hold", type=float, required=True, help="longest hold to certify (s)")
    dg.add_argument("--method", choices=("lqrd", "lifted"), default="lqrd",
                    help="lqrd: the cheapest certified gain of the lqrd family (default); lifted: the gain of the "
                         "least guaranteed cost over every hold pattern, designed by the lifted maps")
    dg.add_argument("--lifted", action="store_true",
                    help="certify the lqrd candidates with the lifted maps (seconds for 20 vehicles)")
    dg.add_argument("--json", action="store_true", help="print one JSON object")

    sm = command("simulate", parents=[scenario, control], help="simulate and draw the diagrams")
    sm.add_argument("--hold", type=float, required=True,
                    help="hold of the instruction (s); with --uncontrolled, the interval at which the state is "
                         "sampled for the verdict")
    sm.add_argument("--uncontrolled", action="store_true",
                    help="no guidance: the guided vehicle drives as an OVM driver")
    sm.add_argument("--horizon", type=float, default=_default(simulate, "horizon"), help="simulated time (s)")
    sm.add_argument("--head-brake", type=_brake, default=None, metavar="DEPTH,DURATION",
                    help="open road: the head's braking event, depth (m/s) and duration (s) "
                         "(default: 2,10 from 5 s)")
    sm.add_argument("--perturbation", type=_pair_of_floats, default=",".join(f"{v:g}" for v in PAPER_PERTURBATION),
                    metavar="DS,DV",
                    help="half-widths of the uniform random initial perturbation of positions (m) and velocities "
                         "(m/s); 0,0 starts at equilibrium (on the open road: the head's wave alone)")
    sm.add_argument("--out", default="traffic.png", help="figure file (time-space and time-velocity diagrams)")

    study = argparse.ArgumentParser(add_help=False)
    s = study.add_argument_group("study output")
    s.add_argument("--out", default="study", help="directory for the rows (JSON lines, resumed) and the figure")
    s.add_argument("--horizon", type=float, default=_default(simulate, "horizon"), help="simulated time per run (s)")
    s.add_argument("--jobs", type=int, default=1, help="local worker processes for the study's points (0: every core)")
    s.add_argument("--scheduler", help="a Dask distributed scheduler's address (pip install '.[cluster]')")
    rp = command("reproduce", help="the paper's whole numerical section: figures, CSV tables, report.md")
    rp.add_argument("--out", default="reproduce", help="directory (its rows are resumed)")
    rp.add_argument("--quick", action="store_true", help="coarse grids (a few minutes)")
    rp.add_argument("--jobs", type=int, default=0, help="local worker processes (default 0: every core)")
    rp.add_argument("--scheduler", help="a Dask distributed scheduler's address (pip install '.[cluster]')")
    sp = command("study", help="the paper's studies: tables, resumable, and figures")
    which = sp.add_subparsers(dest="study", required=True, metavar="STUDY")

    def study_command(name, **kw):
        return which.add_parser(name, formatter_class=_Formatter, **kw)

    t3 = study_command("table-iii", parents=[scenario, study], help="Cor. 1 designs (Table III)")
    t3.add_argument("--deltas", type=float, nargs="+", default=list(_default(studies.table_iii, "deltas")),
                    help="design holds Delta_in (s)")
    t3.add_argument("--objectives", nargs="+", choices=("feasibility", "max_margin"),
                    default=list(_default(studies.table_iii, "objectives")),
                    help="Cor. 1 objectives: any feasible gain, or the largest margin")
    se = study_command("sensitivity", parents=[scenario, study], help="one parameter at a time (Fig. 4, Table II)")
    se.add_argument("--parameter", nargs="+", choices=list(SENSITIVITY_SWEEPS), default=list(SENSITIVITY_SWEEPS),
                    help="parameters to sweep (default: all ten)")
    se.add_argument("--values", type=float, nargs="+",
                    help="sweep values, in the parameter's unit (one parameter only; default: its paper sweep)")
    study_command("design", parents=[scenario, study],
                  help="H2 x k_mult, Cor. 1 and lqrd designs: hold limits and held cost (the front)")
    hd = study_command("designs", parents=[scenario, study],
                       help="H2, Cor. 1, lqrd and lifted guaranteed-cost designs for each hold (Table III redone)")
    hd.add_argument("--holds", type=float, nargs="+", default=list(_default(hold_designs, "holds")),
                    help="holds designed for (s)")
    hd.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES), help="design families")
    hd.add_argument("--no-simulation", action="store_true", help="skip the simulated hold limits")
    wv = study_command("open-road", parents=[scenario, study],
                       help="wave amplification behind a braking head versus hold and guided position")
    wv.add_argument("--holds", type=float, nargs="+", default=list(_default(wave_study, "holds")), help="holds (s)")
    wv.add_argument("--positions", type=int, nargs="+", help="guided positions (default: 1, n / 2, n)")
    he = study_command("human-error", parents=[scenario, study], help="magnitude error and delay (Fig. 8)")
    he.add_argument("--d-nv", type=float, nargs="+", default=list(_default(studies.magnitude_error_study, "levels")),
                    help="non-vanishing magnitude errors d_nv (m/s^2)")
    he.add_argument("--d-v", type=float, nargs="+", default=list(_default(studies.vanishing_error_study, "levels")),
                    help="vanishing magnitude errors d_v (1/s^2, times ||x||)")
    he.add_argument("--reaction-delay", "--sigma", type=float, nargs="+", dest="reaction_delay",
                    default=list(_default(studies.reaction_delay_study, "levels")), help="reaction delays Sigma (s)")
    he.add_argument("--hold", type=float, default=_default(studies.magnitude_error_study, "hold"),
                    help="hold of the ultimate-bound runs (s)")
    tm = study_command("timing", parents=[scenario, study],
                       help="random holds: mean-square limits, expected cost, simulations (drivers at random moments)")
    tm.add_argument("--means", type=float, nargs="+", default=list(_default(timing_study, "means")),
                    help="mean holds (s)")
    tm.add_argument("--spreads", type=float, nargs="+", default=list(_default(timing_study, "spreads")),
                    help="spreads w of uniform holds on [(1 - w) a, a]")
    tm.add_argument("--jitter-delays", type=float, nargs="*", default=list(_default(jitter_study, "delays")),
                    help="shortest reaction delays L of the jitter margin J(L) (none: skip it)")
    tm.add_argument("--jitter-period", type=float, default=_default(jitter_study, "period"),
                    help="sampling period of the jitter margin (s)")
    pn = study_command("penetration", parents=[scenario, study],
                       help="hold limits against the number of guided vehicles, synchronous and staggered")
    pn.add_argument("--counts", type=int, nargs="+", default=list(COUNTS),
                    help="numbers of evenly spaced guided vehicles")
    pn.add_argument("--positions", type=_positions, nargs="+", metavar="I,J,...",
                    help="guided positions of each row instead (for the open road)")
    pn.add_argument("--no-staggered", action="store_true", help="synchronous instructions only")
    pn.add_argument("--no-prop2", action="store_true", help="skip Prop. 2 (its LMIs grow with the inputs)")
    dr = study_command("drivers", parents=[scenario, study],
                       help="hold limits of random populations of drivers, and one certificate for them all")
    dr.add_argument("--spreads", type=float, nargs="+", default=list(_default(drivers_study, "spreads")),
                    help="relative spreads of the drivers' parameters")
    dr.add_argument("--populations", type=int, default=_default(drivers_study, "populations"),
                    help="random populations per spread")
    dr.add_argument("--robust", type=int, help="populations covered by the common certificate (default: all)")
    return ap


def _road(args) -> Road:
    ovm = OVM(args.alpha, args.beta, args.s_st, args.s_go, args.v_max)
    drivers = random_drivers(args.n, args.driver_spread, seed=args.seed, ovm=ovm) if args.driver_spread else ovm
    if args.road == "open":
        return OpenRoad(args.n, args.length / args.n, args.guided, drivers, args.guidance)
    return RingRoad(args.n, args.length, drivers, args.guidance, args.guided)


def _positions(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected positions I,J,... (integers); got {text!r}") from None


def _where(road: Road) -> str:
    who = ("guided vehicle " if road.ninputs == 1 else "guided vehicles ") + ",".join(map(str, road.guided))
    drivers = "" if road.homogeneous else ", drivers who differ"
    if isinstance(road, OpenRoad):
        return f"open road, n={road.n} at {road.equilibrium[0]:g} m, {who}{drivers}"
    return f"ring, n={road.n}, L={road.length} m, {who}{drivers}"


def _pair_of_floats(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers A,B; got {text!r}") from None
    if not (a >= 0 and b >= 0):
        raise argparse.ArgumentTypeError(f"expected two numbers >= 0; got {text!r}")
    return a, b


def _brake(text: str) -> HeadBrake:
    try:
        depth, duration = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected DEPTH,DURATION (m/s, s); got {text!r}") from None
    try:
        return HeadBrake(depth, duration)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _progress(msg: str, quiet: bool) -> float:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)
    return time.perf_counter()


def _random_holds(road, K, args, certified: float) -> dict:
    """The mean-square limit of the holds' family and the expected cost (the paper's H2 weights) at a mean hold."""
    if not 0 < args.spread <= 1:
        raise ValueError(f"--spread must be in (0, 1]; got {args.spread:g}")
    sys = road.sampled_data(K)
    mean = certified if args.mean_hold is None else args.mean_hold
    if not mean > 0:
        raise ValueError(f"--mean-hold must be > 0; got {mean:g}")
    dist = hold_distribution(args.holds, args.spread, mean)
    Q, R = road.cost_weights(args.gamma_s, args.gamma_v, args.gamma_u, convention=args.convention)
    limit = mean_square_limit(sys, args.holds, args.spread)
    cost, periodic = sd.expected_cost(sys, dist, Q, R), sd.held_cost(sys, Q, R, mean)
    return {"holds": args.holds, "spread": args.spread if args.holds == "uniform" else None,
            "mean_square_limit": limit, "mean_hold": mean, "mean_square_stable": math.isfinite(cost),
            # JSON has no infinity: an unbounded cost is null, and mean_square_stable says why
            "expected_cost": cost if math.isfinite(cost) else None,
            "periodic_cost": periodic if math.isfinite(periodic) else None}


def _staggered(road: Road, K, args) -> dict:
    """The staggered period's exact and certified limits (and simulated), each driver at ``i / count``."""
    lim = staggered_limits(road, K, args.resolution, simulate=not args.no_simulation,
                           trajectories=args.trajectories, seed=args.seed)
    out = {"staggered_exact": lim.exact, "staggered_certified": lim.certified, "staggered_certified_gap": lim.gap}
    if not args.no_simulation:
        out["staggered_simulation"] = lim.simulated
    return out


def _hold_limit(args) -> int:
    quiet = args.json
    road = _road(args)
    K = road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult, convention=args.convention)
    what = "" if args.no_lifted else ", lifted maps"
    t0 = _progress(f"certifying: exact periodic limit, Prop. 2 LMIs{what}, Prop. 1 bound ...", quiet)
    lim = hold_limits(road, K, resolution=args.resolution, lifted=not args.no_lifted)
    out = {
        "exact_periodic": lim.exact,
        "lk": lim.lk,
        "lk_certified": lim.lk_result.certified,
        "lk_margin": lim.lk_result.certificate.margin,
        "lyapunov": lim.lyapunov,
        "string_stability": lim.string_stability,
        "seconds_theory": round(time.perf_counter() - t0, 3),
    }
    _progress(f"  certified in {out['seconds_theory']:.1f} s", quiet)
    if lim.lifted_result is not None:
        out["lifted"] = lim.lifted
        out["lifted_certified"] = lim.lifted_result.certified
        out["seconds_lifted"] = round(lim.lifted_result.wall_time, 3)
    if args.staggered:
        t3 = _progress("staggered instructions: exact and certified periods ...", quiet)
        out.update(_staggered(road, K, args))
        out["seconds_staggered"] = round(time.perf_counter() - t3, 3)
    if args.holds:
        t2 = _progress(f"random holds ({args.holds}): mean-square limit and expected cost ...", quiet)
        out.update(_random_holds(road, K, args, out.get("lifted", out["lk"])))
        out["seconds_random_holds"] = round(time.perf_counter() - t2, 3)
    if not args.no_simulation:
        t1 = _progress(f"simulating {args.trajectories} trajectories per hold (binary search) ...", quiet)
        sim = simulation_hold_limit(road, K, resolution=args.resolution, bracket="exact",
                                    trajectories=args.trajectories, seed=args.seed)
        out["simulation"] = sim.delta
        out["simulation_above"] = sim.above
        out["simulation_probes"] = len(sim.probes)
        out["seconds_simulation"] = round(time.perf_counter() - t1, 3)
        _progress(f"  simulated in {out['seconds_simulation']:.1f} s", quiet)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"scenario: {_where(road)}, {road.drivers[0] if road.homogeneous else 'drivers'}, k_mult={args.k_mult}")
    if "simulation" in out:
        above = {"capped": f"stable up to the search's top, {SEARCH_UPPER:g} s",
                 "diverging": "diverging one step above",
                 "inconclusive": "one step above neither converged nor diverging within the horizon"}
        print(f"  simulation hold limit      {out['simulation']:.2f} s   (all {args.trajectories} runs converge; "
              f"{above[out['simulation_above']]}; {out['simulation_probes']} simulated holds)")
    cert = "certified" if out["lk_certified"] else "not certified"
    print(f"  Lyapunov-Krasovskii (P2)   {out['lk']:.2f} s   ({cert}, verified margin {out['lk_margin']:.1e})")
    if "lifted" in out:
        cert = "certified" if out["lifted_certified"] else "not certified"
        print(f"  lifted maps (aperiodic)    {out['lifted']:.2f} s   ({cert})")
    if "mean_square_limit" in out:
        family = "uniform" if args.holds == "uniform" else "exponential"
        print(f"  mean-square limit          {out['mean_square_limit']:.4f} s   (mean of {family} random holds"
              f"{f', spread {args.spread:g}' if family == 'uniform' else ''})")
        def cost(c):
            return "unbounded" if c is None else f"{c:.4g}"
        print(f"  expected cost at mean {out['mean_hold']:.3g} s: {cost(out['expected_cost'])}   "
              f"(periodic hold: {cost(out['periodic_cost'])})")
    if "staggered_exact" in out:
        print(f"  staggered (each driver at i/{road.ninputs} of the period): exact {out['staggered_exact']:.4f} s, "
              f"certified {out['staggered_certified']:.2f} s (every cycle, gaps between half and one "
              f"period/{road.ninputs})" + (f", simulated {out['staggered_simulation']:.2f} s"
                                           if "staggered_simulation" in out else ""))
    print(f"  Lyapunov bound (P1, c'=1)  {out['lyapunov']:.3e} s")
    print(f"  exact periodic limit       {out['exact_periodic']:.4f} s")
    print(f"  OVM string stability       {out['string_stability']:+.4f}  (< 0: the uncontrolled road forms waves)")
    return 0


def _figures():
    """pyplot on the Agg backend: the command only writes files (chosen here, not at import of plots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _design(args) -> int:
    road = _road(args)
    how = "lifted synthesis, least guaranteed cost" if args.method == "lifted" else \
        "lqrd family, cheapest certified first"
    _progress(f"designing for every hold up to {args.hold} s ({how}) ...", args.json)
    res = design_for_hold(road, args.hold, method=args.method, certificate="lifted" if args.lifted else "lk",
                          trajectories=args.trajectories, seed=args.seed)
    out = res.as_dict()
    if args.json:
        print(json.dumps(out))
        return 0
    if not res.certified:
        print(f"no candidate certified for every hold up to {args.hold} s ({res.design.certificate.message})")
        return 0
    if args.method == "lifted":
        print(f"hold {args.hold} s: lifted guaranteed-cost synthesis")
    else:
        print(f"hold {args.hold} s: lqrd designed at {out['lqrd_design_hold']:g} s, scaled by {out['scale']:g}")
    print(f"  certified      {out['certificate']} (margin {out['margin']:.1e}) for every hold <= {args.hold} s")
    print(f"  exact periodic {out['exact_periodic']:.3f} s")
    print(f"  held cost      {out['cost']:.4g} (paper's H2 weights, at the periodic hold {args.hold} s)")
    print(f"  guaranteed     {out['guaranteed_cost']:.4g} (the cost of every hold pattern up to {args.hold} s, "
          "intersample included)")
    print(f"  simulation     {out['simulation_verdict']} at the periodic hold {args.hold} s (paper's criterion: "
          f"{'stable' if out['simulation'] else 'not stable'}), {out['collisions']} trajectories with collisions")
    print(f"  gain (s~1, v~1, ...): {np.array2string(np.array(out['gain']), precision=3, max_line_width=110)}")
    return 0


def _simulate(args) -> int:
    plt = _figures()
    from .plots import time_space, time_velocity

    road = _road(args)
    K = None if args.uncontrolled else road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult,
                                                          convention=args.convention)
    _progress("simulating the uncontrolled road ..." if K is None else f"simulating hold {args.hold} s ...", False)
    open_road = isinstance(road, OpenRoad)
    if args.head_brake is not None and not open_road:
        raise InvalidValueError("--head-brake is for the open road (--road open)")
    head = {"head": args.head_brake} if open_road else {}
    sim = simulate(road, K, args.hold, trajectories=args.trajectories, horizon=args.horizon, seed=args.seed,
                   settle=0.0, diverge=0.0, record_every=0.1 if open_road else 0.25,
                   perturbation=args.perturbation, **head)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    title = "uncontrolled" if K is None else None
    time_space(sim, None if open_road else road.length, title=title, ax=a1)
    time_velocity(sim, guided=sim.guided, title=title, ax=a2)
    fig.savefig(args.out, dpi=120)
    print(sim.summary())
    print(f"figure written to {args.out} (trajectory 0)")
    if open_road and not sim.collided.any():
        if args.perturbation == (0.0, 0.0):
            peak, l2 = wave_amplification(sim)
            print(f"wave at the tail: peak ratio {peak:.3f}, L2 ratio {l2:.3f} (> 1: the head's dip grows)")
        else:
            print("wave at the tail: not measured, the random start dominates it (--perturbation 0,0 shows "
                  "the head's wave alone)")
    return 0


def _study(args) -> int:
    with sweep.config(args.jobs, args.scheduler):
        return _run_study(args)


def _run_study(args) -> int:
    _figures()
    from . import plots

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.study == "open-road":
        args.road = "open"
    road = _road(args)
    opts = dict(trajectories=args.trajectories, seed=args.seed, horizon=args.horizon)
    t0 = _progress(f"study {args.study} on the {_where(road)}; rows resume from {out}/", False)
    name = args.study.replace("-", "_")
    if args.study == "table-iii":
        rows = studies.table_iii(road, args.deltas, args.objectives, checkpoint=out / "table_iii.jsonl", **opts)
        paper = dict(zip(range(1, 9), studies.PAPER_TABLE_III)) if _is_default(args) else {}
        print("Delta_in  objective    certified  simulation  above         exact periodic  paper")
        for r in rows:
            print(f"{r.delta_in:8g}  {r.objective:11s}  {str(r.certified):9s}  {_sim(r.simulation):>10s}  "
                  f"{r.simulation_verdict:12s}  {r.exact:14.3f}  {_paper(paper, r.delta_in)}")
        print(_ABOVE)
        fig, _ = plots.design_figure(rows, paper or None)
    elif args.study == "sensitivity":
        if args.values is not None and len(args.parameter) != 1:
            raise InvalidValueError("--values needs exactly one --parameter")
        rows = sum((studies.sensitivity(p, args.values, road, checkpoint=out / "sensitivity.jsonl", **opts)
                    for p in args.parameter), ())
        paper = studies.PAPER_K_MULT if _is_default(args) else {}
        print("parameter  value     simulation  above         exact periodic  LK (Prop. 2)  Lyapunov (Prop. 1)  "
              "OVM criterion  paper")
        for r in rows:
            exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none <= 100"
            quoted = _paper(paper, r.value) if r.parameter == "k_mult" else "-"
            print(f"{r.parameter:9s}  {r.value:8g}  {_sim(r.simulation):>10s}  {r.simulation_verdict:12s}  "
                  f"{exact:>14s}  {r.lk:12.2f}  {r.lyapunov:18.3e}  {r.string_stability:13.4f}  {quoted}")
        print(_ABOVE)
        print("(>= 10: stable at the top of the paper's search range; exact 'none <= 100': no loss of "
              "stability up to 100 s, so the LK search stops there)")
        print("Table II (min, max over each sweep): Lyapunov bound | OVM criterion; the paper's in brackets")
        for p, (lyap, ovm) in studies.table_ii(rows).items():
            ref_l, ref_o = studies.PAPER_TABLE_II[p] if paper else (None, None)
            print(f"  {p:9s}  ({lyap[0]:.3g}, {lyap[1]:.3g}) [{_pair(ref_l)}] | "
                  f"({ovm[0]:.3g}, {ovm[1]:.3g}) [{_pair(ref_o)}]")
        fig, _ = plots.sensitivity_figure(rows)
    elif args.study == "design":
        rows = design_study(road, checkpoint=out / "design.jsonl", **opts)
        print("family               parameter  exact periodic  certified (P2)  simulation  above         "
              "held cost  |K|")
        for r in rows:
            exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none <= 100"
            print(f"{r.family:20s} {r.parameter:9g}  {exact:>14s}  {r.certified:14.2f}  {_sim(r.simulation):>10s}  "
                  f"{r.simulation_verdict:12s}  {r.cost:9.4g}  {r.gain_norm:.3g}")
        print(_ABOVE)
        print("paper (simulation): " + ", ".join(f"{k} {v} s" for k, v in PAPER_DESIGN_LIMITS.items()))
        fig, _ = plots.design_front_figure(rows, PAPER_DESIGN_LIMITS)
    elif args.study == "designs":
        rows = hold_designs(road, args.holds, args.families, simulate=not args.no_simulation,
                            checkpoint=out / "designs.jsonl", **opts)
        print("hold  family              certified  exact    simulation  held cost  guaranteed  design (s)")
        for r in rows:
            exact = f"{r.exact:.3f}" if math.isfinite(r.exact) else "none<=100"
            print(f"{r.hold:4g}  {r.family:18s}  {r.certified:9.2f}  {exact:>7s}  {_sim(r.simulation):>10s}  "
                  f"{r.cost:9.4g}  {r.guaranteed_cost:10.4g}  {r.seconds:9.1f}")
        print("(certified: the lifted limit, every hold pattern up to it; held cost at the periodic hold; guaranteed: "
              "the verified bound over every hold pattern up to the hold, inf where the gain is not certified)")
        fig, _ = plots.hold_designs_figure(rows)
    elif args.study == "open-road":
        rows = wave_study(road, args.positions, args.holds, horizon=args.horizon, checkpoint=out / "open_road.jsonl")
        print(f"open road, n={road.n} at {road.equilibrium[0]:g} m: the head brakes; amplification at the tail")
        print("guided  hold   peak ratio  L2 ratio  Prop. 4 level  exact periodic")
        for r in rows:
            who = "none" if r.position == 0 else str(r.position)
            print(f"{who:>6s}  {r.hold:5.2f}  {r.peak:10.3f}  {r.l2:8.3f}  {r.level:13.3f}  {r.exact:14.3f}")
        print("(guided none: the platoon without guidance; level inf: Prop. 4 certifies no level at that hold)")
        fig, _ = plots.wave_figure(rows)
    elif args.study == "timing":
        if any(not 0 < w <= 1 for w in args.spreads):
            raise InvalidValueError(f"--spreads must be in (0, 1]; got {args.spreads}")
        if any(not m > 0 for m in args.means):
            raise InvalidValueError(f"--means must be > 0; got {args.means}")
        limits, rows = timing_study(road, args.means, args.spreads, checkpoint=out / "timing", **opts)
        jitter = jitter_study(road, args.jitter_delays, period=args.jitter_period,
                              checkpoint=out / "timing.jitter.jsonl") if args.jitter_delays else ()
        print("limits (s): " + ", ".join(
            f"{r.family}{f' w={r.spread:g}' if r.family == 'uniform' else ''} {r.limit:.3f}" for r in limits))
        print("(certified: every pattern of holds up to it; periodic: one hold repeated; uniform and exponential: "
              "the mean hold where mean-square stability is lost)")
        print("family       spread  mean hold  ms radius  expected cost  converged  collided")
        for r in rows:
            print(f"{r.family:11s}  {r.spread:6g}  {r.mean:9.3g}  {r.radius:9.4f}  {r.cost:13.4g}  "
                  f"{r.converged:4d}/{r.runs:<4d}  {r.collided:8d}")
        if jitter:
            print(f"jitter margin at a period of {args.jitter_period:g} s (every delay in [L, L + J]):")
            print("    L (s)  lifted J  Kao-Lincoln J  exact bound  seconds")
            for j in jitter:
                print(f"  {j.delay:7g}  {j.lifted:8.4f}  {j.frequency:13.4f}  {j.upper:11.4f}  {j.seconds:7.1f}")
        fig, _ = plots.timing_figure(limits, rows, jitter)
    elif args.study == "penetration":
        rows = penetration_study(road, args.counts, positions=args.positions, staggered=not args.no_staggered,
                                 prop2=not args.no_prop2, checkpoint=out / "penetration.jsonl", **opts)
        print("guided              timing       exact   certified  Prop. 2  simulated  seconds")
        for r in rows:
            print(f"{r.guided:18s}  {r.timing:11s}  {r.exact:6.3f}  {r.certified:9.2f}  {r.prop2:7.2f}  "
                  f"{_sim(r.simulated):>9s}  {r.seconds:7.1f}")
        print("(staggered: the period at which each guided driver is refreshed, driver i at i / count of it; "
              "certified: every cycle in that order with consecutive updates between half and one period / count "
              "apart)")
        fig, _ = plots.penetration_figure(rows)
    elif args.study == "drivers":
        rows, robust = drivers_study(road, args.spreads, populations=args.populations, robust=args.robust,
                                     checkpoint=out / "drivers")
        print("spread  population  exact   lifted")
        for r in rows:
            print(f"{r.spread:6g}  {r.population:10d}  {r.exact:6.3f}  {r.lifted:6.2f}")
        for r in robust:
            print(f"spread {r.spread:g}: one certificate for {r.populations} populations up to {r.robust:.2f} s "
                  f"(least exact limit {r.least_exact:.3f} s; {r.seconds:.0f} s)")
        fig, _ = plots.drivers_figure(rows, robust)
    else:
        name = "human_error"
        mag = studies.magnitude_error_study(road, args.d_nv, args.hold, checkpoint=out / "magnitude.jsonl", **opts)
        van = studies.vanishing_error_study(road, args.d_v, checkpoint=out / "vanishing.jsonl", **opts)
        dly = studies.reaction_delay_study(road, args.reaction_delay, checkpoint=out / "reaction_delay.jsonl", **opts)
        for title, rows, what in (("non-vanishing error d_nv", mag, "ultimate bound"),
                                  ("vanishing error d_v", van, "hold limit (s)"),
                                  ("reaction delay Sigma (s)", dly, "hold limit (s)")):
            verdict = "verdict of the runs" if rows is mag else "above the limit"
            print(f"{title}: level, simulated {what}, {verdict}, Lyapunov theory, exact periodic, LK certificate")
            for r in rows:
                print(f"  {r.level:6g}  {r.simulated:10.4g}  {r.verdict:12s}  {r.theory:10.4g}  {r.exact:10.4g}  "
                      f"{r.lk:10.4g}")
        print(_ABOVE)
        fig, _ = plots.human_error_figure(mag, van, dly)
    fig.savefig(out / f"{name}.png", dpi=120)
    print(f"figure written to {out / (name + '.png')}")
    _progress(f"study {args.study}: {time.perf_counter() - t0:.1f} s", False)
    return 0


def _reproduce(args) -> int:
    from .reproduce import reproduce

    _progress(f"reproducing the paper's numerical section into {args.out}/ ({'quick' if args.quick else 'full'})",
              False)
    report = reproduce(args.out, quick=args.quick, jobs=args.jobs, scheduler=args.scheduler)
    print(f"report written to {report}")
    return 0


_ABOVE = ("(simulation: the longest hold whose runs all converge without collision, the paper's criterion; "
          "above: what the runs one grid step higher do, diverging or inconclusive, neither within the horizon)")


def _sim(value: float) -> str:
    """A simulation hold limit, marked when it is the search's upper end."""
    return f">= {value:.2f}" if value >= SEARCH_UPPER else f"{value:.2f}"


def _pair(values) -> str:
    return "-" if values is None else f"{values[0]:.3g}, {values[1]:.3g}"


def _paper(values: dict, key: float) -> str:
    return f"{values[key]:.2f}" if key in values else "-"


def _is_default(args) -> bool:
    d = OVM()
    return (args.n, args.length, args.guidance, args.guided, args.driver_spread) == (
        20, 400.0, "acceleration", (1,), 0.0) and all(
        getattr(args, k) == getattr(d, k) for k in ("alpha", "beta", "s_st", "s_go", "v_max"))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``traffic`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        The exit status: 0, or 2 for bad input (the message on stderr).
    """
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sd.HoldLimitWarning)
            commands = {"hold-limit": _hold_limit, "design": _design, "simulate": _simulate, "study": _study,
                        "reproduce": _reproduce}
            return commands[args.command](args)
    except ValueError as exc:
        print(f"traffic: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
