"""traffic hold-limit: the hold limits of one scenario by every method."""

from __future__ import annotations

import math
import time
from typing import Any

import sampledata as sd

from ..limits import hold_limits
from ..mixed_study import staggered_limits
from ..road import Road
from ..simulated_limit import SEARCH_UPPER, simulation_hold_limit
from ..timing_study import almost_sure_limit, hold_law, mean_square_limit
from ._common import _default, _road, _where, certify_estimate, print_json, quiet, renamed, stage, warn_size


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    hl = command("hold-limit", parents=[scenario, control], help="hold limits by every method")
    hl.add_argument("--resolution", type=float, default=_default(hold_limits, "resolution"),
                    help="grid of the certified and simulated limits (s)")
    hl.add_argument("--no-simulation", action="store_true", help="skip the nonlinear simulation search")
    hl.add_argument("--json", action="store_true", help="print one JSON object")
    hl.add_argument("--random-holds", "--holds", dest="holds", choices=("uniform", "exponential"),
                    action=renamed("--holds", "--random-holds", "--holds is a list of holds in the studies"),
                    help="random independent holds: also the mean-square and almost-sure limits and the expected cost "
                         "(--holds, its spelling of 0.2, is a list of holds in the studies)")
    hl.add_argument("--spread", type=float, default=1.0,
                    help="uniform holds on [(1 - spread) a, a] (default 1: on [0, a])")
    hl.add_argument("--mean-hold", type=float,
                    help="mean hold of the expected cost (default: half the mean-square limit, where the cost is "
                         "finite; the limits are mean holds, as the API's timing study gives them)")
    hl.add_argument("--no-almost-sure", action="store_true",
                    help="with --holds, skip the almost-sure limit (its scan bounds the Lyapunov exponent many times)")
    hl.add_argument("--no-lifted", action="store_true",
                    help="skip the lifted-map certificate (tighter than Prop. 2; seconds for 20 vehicles)")
    hl.add_argument("--staggered", action="store_true",
                    help="also each guided driver's instruction at its own phase of the period (i / count)")


def _check(args) -> None:
    """The values, before any work starts."""
    if not args.resolution > 0:
        raise ValueError(f"--resolution must be > 0; got {args.resolution:g}")
    if not 0 < args.spread <= 1:
        raise ValueError(f"--spread must be in (0, 1]; got {args.spread:g}")
    if args.mean_hold is not None and not args.mean_hold > 0:
        raise ValueError(f"--mean-hold must be > 0; got {args.mean_hold:g}")


def _random_holds(road, K, args) -> dict:
    """The mean-square and almost-sure limits of the holds' family, and the expected cost at a mean hold."""
    sys = road.sampled_data(K)
    limit = mean_square_limit(sys, args.holds, args.spread)
    # the certified hold as a mean lay beyond the limit: the default cost was always unbounded
    mean = 0.5 * limit if args.mean_hold is None else args.mean_hold
    dist = hold_law(args.holds, args.spread, mean)
    Q, R = road.cost_weights(args.gamma_s, args.gamma_v, args.gamma_u, convention=args.convention)
    cost, periodic = sd.expected_cost(sys, Q, R, dist), sd.held_cost(sys, Q, R, mean)
    return {"holds": args.holds, "spread": args.spread if args.holds == "uniform" else None,
            "mean_square_limit": limit,
            "almost_sure_limit": None if args.no_almost_sure else almost_sure_limit(sys, args.holds, args.spread),
            "mean_hold": mean, "mean_square_stable": cost.verdict is sd.Verdict.STABLE,
            # JSON has no infinity: an unbounded cost is null, and mean_square_stable says why
            "expected_cost": float(cost) if math.isfinite(cost.upper) else None,
            "expected_cost_bracket": [cost.lower, cost.upper] if math.isfinite(cost.upper) else None,
            "periodic_cost": periodic if math.isfinite(periodic) else None}


def _staggered(road: Road, K, args) -> dict:
    """The staggered period's exact and certified limits (and simulated), each driver at ``i / count``."""
    lim = staggered_limits(road, K, args.resolution, simulate=not args.no_simulation,
                           trajectories=args.trajectories, seed=args.seed)
    out = {"staggered_exact": lim.exact, "staggered_certified": lim.certified, "staggered_certified_gap": lim.gap}
    if not args.no_simulation:
        out["staggered_simulation"] = lim.simulated
    return out


#: Grids of the certificate for drivers who decide every T s, coarsest first (SUMO's step): every update on it.
CERTIFICATE_STEPS = (0.1, 0.05, 0.02, 0.01)


def _action_step(road: Road, K, args) -> dict:
    """Drivers who decide every T s: the exact periodic limit and the certificate for every pattern and offset."""
    t0 = time.perf_counter()
    T = float(road.action_step or 0.0)
    if abs(T / args.resolution - round(T / args.resolution)) > 1e-9:
        raise ValueError(f"--action-step {T:g} must be a multiple of --resolution {args.resolution:g}")
    lim = sd.multirate_periodic_limit(road.multirate_loop(K, args.resolution, step=args.resolution), 1)
    out: dict[str, Any] = {
        "action_step": T, "exact_periodic": lim.delta,
        "exact_periodic_first_unstable": None if lim.bounded else float(lim.holds[-1]),
        "exact_periodic_radius": None if lim.bounded else float(lim.radii[-1]),
        "seconds_theory": round(time.perf_counter() - t0, 3)}
    if args.no_lifted:
        return out
    # the coarsest grid the action step lies on: its clock has T / step offsets, one map each per gap
    step = next((g for g in CERTIFICATE_STEPS if abs(T / g - round(T / g)) < 1e-9), args.resolution)
    loop = road.multirate_loop(K, step, step=step)
    t1 = time.perf_counter()
    cert = sd.multirate_hold_limit(loop, progress=not args.quiet)
    out.update({"lifted": cert.delta if cert.certified else 0.0, "lifted_certified": cert.certified,
                "lifted_grid": step, "lifted_shortest": T, "seconds_lifted": round(time.perf_counter() - t1, 3)})
    if not cert.certified:
        clocks = round(T / step)
        size = loop.system.nstates + len(loop.groups[0])
        out["not_certified_because"] = (
            f"no one quadratic Lyapunov function of the state and the drivers' held accelerations serves every "
            f"offset of the drivers' clock ({clocks} on the {step:g} s grid) even at gaps of {T:g} s; one matrix per "
            f"offset might, an SDP of {clocks} x {size * (size + 1) // 2} unknowns not built yet")
    return out


def _simulated(road: Road, K, args, hush: bool, bracket) -> dict:
    """The simulated hold limit's keys: the binary search of `args.trajectories` runs per hold within `bracket`."""
    with stage(f"simulating {args.trajectories} trajectories per hold (binary search) ...", "simulated", hush) as t1:
        sim = simulation_hold_limit(road, K, resolution=args.resolution, bracket=bracket,
                                    trajectories=args.trajectories, seed=args.seed)
    return {"simulation": sim.delta, "simulation_above": sim.above, "simulation_probes": len(sim.probes),
            "seconds_simulation": round(time.perf_counter() - t1, 3)}


def _answer(out: dict, args) -> str:
    """The plain sentence first: the hold certified for every pattern, the periodic limit, what simulation saw."""
    if "action_step" in out:
        T = out["action_step"]
        if out.get("lifted_certified"):
            text = (f"With drivers who decide every {T:g} s, the instruction may be held up to {out['lifted']:.2f} s "
                    f"between updates, for every pattern of holds between {T:g} s and that on the "
                    f"{out['lifted_grid']:g} s grid and every offset of the drivers' clock (certified)")
        elif "lifted" in out:
            text = f"With drivers who decide every {T:g} s, no hold is certified ({out['not_certified_because']})"
        else:
            text = f"With drivers who decide every {T:g} s"
        text += (f"; held periodically, every driver deciding in step with the instruction from t = 0, up to "
                 f"{out['exact_periodic']:.4g} s (exact)")
        if "simulation" in out:
            text += f"; {args.trajectories} nonlinear simulations converge up to {out['simulation']:.2f} s"
        return text + "."
    methods = [(out.get("lifted_certified"), out.get("lifted"), "the lifted maps"),
               (out["lk_certified"], out["lk"], "Prop. 2, Lyapunov-Krasovskii")]
    certified = max(((v, how) for ok, v, how in methods if ok and v and v > 0), default=None)
    if certified is None:
        head = "No hold is certified for every pattern of holds"
    else:
        head = (f"The instruction may be held up to {certified[0]:.2f} s between updates, for every pattern of "
                f"holds (certified by {certified[1]})")
    text = f"{head}; held periodically, up to {out['exact_periodic']:.4f} s (exact)"
    if "simulation" in out:
        text += f"; {args.trajectories} nonlinear simulations converge up to {out['simulation']:.2f} s"
    text += "."
    if "simulation" in out and certified is not None and out["simulation"] < certified[0]:
        text += ("\nThe simulations stop below the certified hold: the certificate is of the linearised loop, and "
                 "a run counts only if it converges within the horizon from its perturbation.")
    return text


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    hush = quiet(args)
    _check(args)
    road = _road(args, action_step=True)
    warn_size(road, quiet(args))
    K = road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult, convention=args.convention)
    if road.action_step is not None:
        return _run_action_step(road, K, args, hush)
    what = "" if args.no_lifted else ", lifted maps"
    with stage(f"certifying: exact periodic limit, Prop. 2 LMIs{what}, Prop. 1 bound ...", "certified", hush,
               certify_estimate(road)) as t0:
        lim = hold_limits(road, K, resolution=args.resolution, lifted=not args.no_lifted, progress=not hush)
    out: dict[str, Any] = {
        "exact_periodic": lim.exact,
        "lk": lim.lk,
        "lk_certified": lim.lk_result.certified,
        "lk_margin": lim.lk_result.certificate.margin,
        "lyapunov": lim.lyapunov,
        "string_stability": lim.string_stability,
        "seconds_theory": round(time.perf_counter() - t0, 3),
    }
    if lim.lifted_result is not None:
        out["lifted"] = lim.lifted
        out["lifted_certified"] = lim.lifted_result.certified
        out["seconds_lifted"] = round(lim.lifted_result.wall_time, 3)
    if args.staggered:
        with stage("staggered instructions: exact and certified periods ...", "staggered", hush) as t3:
            out.update(_staggered(road, K, args))
        out["seconds_staggered"] = round(time.perf_counter() - t3, 3)
    if args.holds:
        with stage(f"random holds ({args.holds}): mean-square and almost-sure limits, expected cost ...",
                   "random holds", hush) as t2:
            out.update(_random_holds(road, K, args))
        out["seconds_random_holds"] = round(time.perf_counter() - t2, 3)
    if not args.no_simulation:
        out.update(_simulated(road, K, args, hush, "exact"))
    if args.json:
        print_json(out)
        return 0
    print(_answer(out, args))
    print(f"scenario: {_where(road)}, {road.drivers[0] if road.homogeneous else 'drivers who differ'}; "
          f"controller: the road's H2 state feedback, k_mult {args.k_mult:g}")
    if "simulation" in out:
        above = {"capped": f"stable up to the search's top, {SEARCH_UPPER:g} s",
                 "diverging": "diverging one step above",
                 "inconclusive": "one step above neither converged nor diverging within the horizon",
                 "spent": "the time limit stopped the search"}
        print(f"  simulation hold limit      {out['simulation']:.2f} s   (all {args.trajectories} runs converge; "
              f"{above[out['simulation_above']]}; {out['simulation_probes']} simulated holds)")
    cert = "certified" if out["lk_certified"] else "not certified"
    print(f"  Lyapunov-Krasovskii (P2)   {out['lk']:.2f} s   ({cert}, verified margin {out['lk_margin']:.1e})")
    if "lifted" in out:
        cert = "certified" if out["lifted_certified"] else "not certified"
        print(f"  lifted maps (aperiodic)    {out['lifted']:.2f} s   ({cert})")
    if "mean_square_limit" in out:
        family = "uniform" if args.holds == "uniform" else "exponential"
        longest = (f"; their longest hold is {out['mean_square_limit'] / (1 - args.spread / 2):.4f} s"
                   if family == "uniform" else "")
        print(f"  mean-square limit          {out['mean_square_limit']:.4f} s   (mean hold of {family} random holds"
              f"{f', spread {args.spread:g}' if family == 'uniform' else ''}{longest}; proved stable at it)")
        if out["almost_sure_limit"] is not None:
            print(f"  almost-sure limit          {out['almost_sure_limit']:.4f} s   (mean hold up to which one run is "
                  f"certified to converge: the Lyapunov exponent's bound < 0)")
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
    print(f"  string stability           {out['string_stability']:+.4f} {road.string_criterion}; < 0: the "
          "uncontrolled road forms waves")
    return 0



def _run_action_step(road: Road, K, args, hush: bool) -> int:
    """hold-limit with --action-step: the exact periodic limit and the simulations bracketed by it."""
    if args.staggered or args.holds:
        raise ValueError("--staggered and --random-holds are not supported with --action-step yet; leave them out")
    what = "" if args.no_lifted else " and the certificate for every pattern and clock offset"
    with stage(f"the drivers deciding every {road.action_step:g} s: exact periodic limit{what} ...", "certified",
               hush):
        out = _action_step(road, K, args)
    if not args.no_simulation:
        exact = out["exact_periodic"]
        out.update(_simulated(road, K, args, hush, (exact - 0.1, exact + 0.1)))
    if args.json:
        print_json(out)
        return 0
    print(_answer(out, args))
    print(f"scenario: {_where(road)}, {road.drivers[0] if road.homogeneous else 'drivers who differ'}, the drivers "
          f"deciding every {road.action_step:g} s; controller: the road's H2 state feedback, k_mult {args.k_mult:g}")
    if out["exact_periodic_first_unstable"] is not None:
        print(f"  exact periodic limit       {out['exact_periodic']:.4g} s   (spectral radius "
              f"{out['exact_periodic_radius']:.4f} over the hyperperiod at {out['exact_periodic_first_unstable']:.4g} "
              "s)")
    if "simulation" in out:
        print(f"  simulation hold limit      {out['simulation']:.2f} s   ({out['simulation_probes']} simulated holds)")
    if "lifted" in out:
        cert = "certified" if out["lifted_certified"] else "not certified"
        print(f"  lifted, every clock offset {out['lifted']:.2f} s   ({cert}; gaps from {out['lifted_shortest']:g} s "
              f"on the {out['lifted_grid']:g} s grid, {out['seconds_lifted']:.1f} s)")
    return 0
