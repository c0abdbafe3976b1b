"""traffic simulate: the nonlinear road under held guidance, and its diagrams."""

from __future__ import annotations

import pathlib

from sampledata.errors import InvalidValueError

from ..scenarios import wave_amplification
from ..simulate import PAPER_PERTURBATION, simulate
from ._common import _brake, _default, _done, _figures, _pair_of_floats, _progress, _road, quiet


def add(command, scenario, control, study) -> None:
    """The subcommand's parser."""
    sm = command("simulate", parents=[scenario, control], help="simulate and draw the diagrams")
    sm.add_argument("--hold", type=float, required=True,
                    help="hold of the instruction (s); with --uncontrolled, the interval at which the state is "
                         "sampled for the verdict")
    sm.add_argument("--uncontrolled", action="store_true",
                    help="no guidance: the guided vehicle drives as a human driver of its model")
    sm.add_argument("--horizon", type=float, default=_default(simulate, "horizon"), help="simulated time (s)")
    sm.add_argument("--head-brake", type=_brake, default=None, metavar="DEPTH,DURATION",
                    help="open road: the head's braking event, depth (m/s) and duration (s) "
                         "(default: 2,10 from 5 s)")
    sm.add_argument("--perturbation", type=_pair_of_floats, default=None, metavar="DS,DV",
                    help="half-widths of the uniform random initial perturbation of positions (m) and velocities "
                         "(m/s); 0,0 starts at equilibrium (on the open road: the head's wave alone). Default: "
                         + ",".join(f"{v:g}" for v in PAPER_PERTURBATION) + ", the paper's, for point vehicles "
                         "(the OVM); a quarter of the smallest gap and of v* for vehicles of a length")
    sm.add_argument("--out", default="traffic.png", help="figure file (time-space and time-velocity diagrams)")


def _answer(sim, args) -> str:
    """The plain sentence first: what the runs did."""
    runs = len(sim.converged)
    held = "without guidance" if args.uncontrolled else f"with the instruction held for {args.hold:g} s"
    return (f"{held.capitalize()}, {int(sim.converged.sum())} of {runs} runs converged to the equilibrium and "
            f"{int(sim.collided.sum())} collided within {args.horizon:g} s ({sim.verdict.label}).")


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    plt = _figures()
    from ..plots import time_space, time_velocity

    folder = pathlib.Path(args.out).resolve().parent
    if not folder.is_dir():  # before the run, not after it
        raise InvalidValueError(f"--out {args.out}: the folder {folder} does not exist")
    road = _road(args)
    K = None if args.uncontrolled else road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult,
                                                          convention=args.convention)
    t0 = _progress("simulating the uncontrolled road ..." if K is None else f"simulating hold {args.hold} s ...",
                   quiet(args))
    open_road = not road.closed
    if args.head_brake is not None and not open_road:
        raise InvalidValueError("--head-brake is for the open road (--road open)")
    head = {"head": args.head_brake} if open_road else {}
    sim = simulate(road, K, args.hold, trajectories=args.trajectories, horizon=args.horizon, seed=args.seed,
                   settle=0.0, diverge=0.0, record_every=0.1 if open_road else 0.25,
                   perturbation=args.perturbation, **head)
    _done(t0, "simulated", quiet(args))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    title = "uncontrolled" if K is None else None
    time_space(sim, None if open_road else road.length, title=title, ax=a1)
    time_velocity(sim, guided=sim.guided, title=title, ax=a2)
    fig.savefig(args.out, dpi=120)
    print(_answer(sim, args))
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

