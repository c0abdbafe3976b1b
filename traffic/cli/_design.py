"""traffic design: the cheapest gain certified for every hold up to a given one."""

from __future__ import annotations


import numpy as np

from ..design import design_for_hold
from ._common import _road, print_json, quiet, stage, warn_size


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    dg = command("design", parents=[scenario], help="the cheapest gain certified for every hold up to --hold")
    dg.add_argument("--hold", type=float, required=True, help="longest hold to certify (s)")
    dg.add_argument("--method", choices=("lqrd", "lifted"), default="lqrd",
                    help="lqrd: the cheapest certified gain of the lqrd family (default); lifted: the gain of the "
                         "least guaranteed cost over every hold pattern, designed by the lifted maps")
    dg.add_argument("--lifted", action="store_true",
                    help="certify the lqrd candidates with the lifted maps (seconds for 20 vehicles)")
    dg.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    road = _road(args)
    warn_size(road, quiet(args))
    how = "lifted synthesis, least guaranteed cost" if args.method == "lifted" else \
        "lqrd family, cheapest certified first"
    with stage(f"designing for every hold up to {args.hold} s ({how}) ...", "designed", quiet(args)):
        res = design_for_hold(road, args.hold, method=args.method, certificate="lifted" if args.lifted else "lk",
                              trajectories=args.trajectories, seed=args.seed)
    out = res.as_dict()
    if args.json:
        print_json(out)
        return 0
    if not res.certified:
        print(f"No gain is certified for every hold up to {args.hold:g} s: {res.design.certificate.message}")
        return 0
    cert = res.design.certificate
    if args.method == "lifted":
        what = "the lifted guaranteed-cost synthesis"
    else:
        what = f"the lqrd gain of a {out['lqrd_design_hold']:g} s hold, scaled by {out['scale']:g}"
    form = cert.form.title if cert.form else "no form"
    print(f"A gain for every hold up to {args.hold:g} s: {what}, certified by {form}; its cost is "
          f"{out['cost']:.4g} held periodically for {args.hold:g} s and at most "
          f"{out['guaranteed_cost']:.4g} for any pattern of holds.")
    print(f"  certified      {form} (margin {out['margin']:.1e}) for every hold <= {args.hold} s")
    print(f"  exact periodic {out['exact_periodic']:.3f} s")
    print(f"  held cost      {out['cost']:.4g} (paper's H2 weights, at the periodic hold {args.hold} s)")
    print(f"  guaranteed     {out['guaranteed_cost']:.4g} (the cost of every hold pattern up to {args.hold} s, "
          "intersample included)")
    print(f"  simulation     {out['simulation_verdict']} at the periodic hold {args.hold} s (paper's criterion: "
          f"{'stable' if out['simulation'] else 'not stable'}), {out['collisions']} trajectories with collisions")
    K = np.atleast_2d(np.array(out["gain"]))
    labels = road.plant().state_labels
    row, col = np.unravel_index(int(np.argmax(np.abs(K))), K.shape)
    where = f" on {labels[col]}" if col < len(labels) else ""
    print(f"  gain           {K.size} entries, largest |K| {abs(K[row, col]):.3g}{where} (every entry: --json)")
    return 0
