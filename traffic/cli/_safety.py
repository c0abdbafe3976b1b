"""traffic safety: the largest perturbation (and, on the open road, head braking depth) certified collision-free."""

from __future__ import annotations

import time

from ..instructions import rounded_band
from ..open_road import OpenRoad
from ..safety import braking_depth, multirate_safe_perturbation, safe_perturbation
from ..simulate import PAPER_PERTURBATION
from ._common import (_road, accel_bounds, _where, certify_estimate, positive, print_json, quiet, refuse_unused,
                      stage, warn_size)

#: The safe set takes about this many times the certificates of `traffic hold-limit` (measured: 20 s for the
#: default ring, whose certificates take 3 s).
SAFETY_FACTOR = 7.0


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    sf = command("safety", parents=[scenario, control],
                 help="the largest initial perturbation certified collision-free for every hold pattern up to "
                      "--hold (and the head's braking depth on the open road)")
    sf.add_argument("--hold", type=float, required=True, help="longest hold to certify (s)")
    sf.add_argument("--allow-brake", action="store_true",
                    help="certify spacings above the safe distance only, not the emergency brake untriggered")
    sf.add_argument("--linear-only", action="store_true",
                    help="skip the nonlinear OVM's certificate (three more SDPs)")
    sf.add_argument("--quantum", type=positive, default=None, metavar="Q",
                    help="instructions rounded to multiples of Q (m/s^2, or m/s for velocity guidance): also the "
                         "band every run ends in (JSON ultimate_bound: dv in m/s, ds in m)")
    sf.add_argument("--accel-bounds", type=accel_bounds, default=None, metavar="LO,HI",
                    help="comfortable accelerations (m/s^2, LO < 0 < HI) the instruction is saturated to: the "
                         "perturbation certified is then one from which it never saturates")
    sf.add_argument("--json", action="store_true", help="print one JSON object")


def _box(scale: float) -> dict:
    ds, dv = PAPER_PERTURBATION
    return {"scale": scale, "dp": scale * ds, "dv": scale * dv}


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    refuse_unused(args, ("trajectories",), "traffic safety (it certifies, it does not simulate)")
    road = _road(args, action_step=True)
    if road.action_step is not None and (args.quantum is not None or args.accel_bounds is not None
                                         or isinstance(road, OpenRoad)):
        raise ValueError("--action-step takes the ring's safe perturbation only: leave out --quantum, --accel-bounds "
                         "and --road open")
    warn_size(road, quiet(args))
    K = road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult, convention=args.convention)
    brake = not args.allow_brake
    hush = quiet(args)
    if road.action_step is not None:
        return _action_step(road, K, args, brake, hush)
    with stage(f"certifying a safe perturbation for every hold pattern up to {args.hold:g} s ...", "certified", hush,
               SAFETY_FACTOR * certify_estimate(road)) as t0:
        res = safe_perturbation(road, K, args.hold, brake=brake, nonlinear=not args.linear_only,
                                accel_bounds=args.accel_bounds)
    out: dict = {"hold": args.hold, "brake_untriggered": brake, "certified": res.certified,
                 "perturbation": dict(_box(res.paper_scale), radius=res.radius, binding=res.binding,
                                      accel_bounds=None if args.accel_bounds is None else list(args.accel_bounds)),
                 "nonlinear": None if args.linear_only else dict(_box(res.nonlinear_scale),
                                                                 radius=res.nonlinear_radius),
                 "braking_depth": None}
    if isinstance(road, OpenRoad):
        with stage("the head's braking depth ...", "braking depth", hush):
            depth = braking_depth(road, K, args.hold, brake=brake)
        out["braking_depth"] = {"certified": depth.certified, "linear": depth.depth,
                                "nonlinear": depth.nonlinear_depth}
    if args.quantum is not None:
        with stage(f"the band of instructions rounded to {args.quantum:g} ...", "band", hush):
            band = rounded_band(road, K, args.hold, args.quantum)
        out["ultimate_bound"] = {"quantum": args.quantum, "certified": band.certified, "dv": band.dv, "ds": band.ds,
                                 "inside_safe": band.inside_safe, "periodic_dv": band.periodic_dv,
                                 "periodic_ds": band.periodic_ds}
    out["seconds"] = round(time.perf_counter() - t0, 2)
    if args.json:
        print_json(out)
        return 0
    if not res.certified:
        print(f"No initial perturbation is certified collision-free for every hold pattern up to {args.hold:g} s: "
              f"{res.safe.status.message}")
        return 0
    p = out["perturbation"]
    best = out["nonlinear"] if out["nonlinear"] is not None and out["nonlinear"]["scale"] > 0 else p
    kind = _kinds(road)
    which = f"the nonlinear {kind}" if best is out["nonlinear"] else "the linearised loop"
    print(f"Every start within |dp| <= {best['dp']:.3g} m and |dv| <= {best['dv']:.3g} m/s of equilibrium keeps every "
          f"spacing above the safe distance{' with the emergency brake untriggered' if brake else ''}, for every "
          f"hold pattern up to {args.hold:g} s (certified for {which}).")
    print(f"scenario: {_where(road)}; every hold pattern up to {args.hold:g} s; spacings above the safe distance"
          + (", emergency brake untriggered" if brake else "")
          + ("" if args.accel_bounds is None else
             f"; the instruction within [{args.accel_bounds[0]:g}, {args.accel_bounds[1]:g}] m/s^2 (never saturated)"))
    print(f"  linear loop     the paper's perturbation x {p['scale']:.4f}: |dp| <= {p['dp']:.3g} m, "
          f"|dv| <= {p['dv']:.3g} m/s (any shape: |(dp, dv)| <= {p['radius']:.3g}); binding: {p['binding']}")
    if out["nonlinear"] is not None:
        q = out["nonlinear"]
        print(f"  nonlinear {kind:5s} the paper's perturbation x {q['scale']:.4g}: |dp| <= {q['dp']:.3g} m, "
              f"|dv| <= {q['dv']:.3g} m/s (the linearisation's remainder bounded on the set)")
    if out["braking_depth"] is not None:
        d = out["braking_depth"]
        print(f"  head braking    any head velocity within {d['linear']:.3g} m/s of v* (linear loop), "
              f"{d['nonlinear']:.3g} m/s (nonlinear {kind}), from equilibrium")
    if "ultimate_bound" in out:
        u = out["ultimate_bound"]
        where = "inside the safe set" if u["inside_safe"] else "not inside the safe set"
        state = f"certified, {where}" if u["certified"] else "not certified"
        print(f"  rounded to {u['quantum']:g}  every run ends within |dv| <= {u['dv']:.3g} m/s, "
              f"|ds| <= {u['ds']:.3g} m of equilibrium ({state})")
    print(f"  ({out['seconds']:.1f} s)")
    return 0


def _action_step(road, K, args, brake: bool, hush: bool) -> int:
    """safety with --action-step: the safe box of the multirate certificate (linear loop, grid times)."""
    with stage(f"certifying a safe perturbation, the drivers deciding every {road.action_step:g} s ...", "certified",
               hush) as t0:
        res = multirate_safe_perturbation(road, K, args.hold, brake=brake)
    out = {"hold": args.hold, "action_step": road.action_step, "brake_untriggered": brake, "certified": res.certified,
           "perturbation": dict(_box(res.paper_scale), radius=res.radius, binding=res.binding, accel_bounds=None),
           "nonlinear": None, "braking_depth": None, "seconds": round(time.perf_counter() - t0, 2)}
    if args.json:
        print_json(out)
    elif not res.certified:
        print(f"No initial perturbation is certified for drivers who decide every {road.action_step:g} s and every "
              f"pattern of gaps from {road.action_step:g} s up to {args.hold:g} s: {res.safe.status.message}")
    else:
        p = out["perturbation"]
        print(f"Every start within |dp| <= {p['dp']:.3g} m and |dv| <= {p['dv']:.3g} m/s of equilibrium keeps every "
              f"spacing above the safe distance at every 0.1 s, for drivers who decide every {road.action_step:g} s "
              f"and every pattern of the instruction's gaps from {road.action_step:g} s up to {args.hold:g} s "
              f"(certified for the linearised loop; binding: {p['binding']}; {out['seconds']:.1f} s).")
    return 0


def _kinds(road) -> str:
    """The drivers' model names, "OVM" or "IDM and FVDM"."""
    return " and ".join(dict.fromkeys(type(d).__name__ for d in road.drivers))
