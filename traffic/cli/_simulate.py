"""traffic simulate: the nonlinear road under held guidance, and its diagrams."""

from __future__ import annotations

import pathlib

from sampledata.errors import InvalidValueError

import math
import time

import numpy as np

from ..onramp import MEASURED, UPSTREAM
from ..scenarios import wave_amplification
from ..simulate import PAPER_PERTURBATION, simulate
from ..sumo import CAR_FOLLOWING, simulate_sumo
from ._common import (_brake, _default, _figures, _pair_of_floats, _road, accel_bounds, positive, print_json, quiet,
                      stage)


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
    sm.add_argument("--engine", choices=("numba", "sumo"), default="numba",
                    help="the simulator: ours (forward Euler, dt 0.01 s) or Eclipse SUMO (dt 0.1 s, its own IDM "
                         "drivers, on the ring or the open road; pip install '.[sumo]')")
    sm.add_argument("--car-following", choices=CAR_FOLLOWING, default="IDM",
                    help="SUMO: its model of the human drivers (IDM with the road's parameters, or Krauss)")
    sm.add_argument("--safe-speed", action="store_true",
                    help="SUMO: keep its safe-speed checks on the guided vehicles (an instruction that would run into "
                         "the leader is overridden; the analogue of our emergency brake)")
    sm.add_argument("--quantum", type=positive, default=None, metavar="Q",
                    help="instructions rounded to multiples of Q (m/s^2, or m/s for velocity guidance), as a driver "
                         "reads them")
    sm.add_argument("--accel-bounds", type=accel_bounds, default=None, metavar="LO,HI",
                    help="comfortable accelerations (m/s^2, LO < 0 < HI): each instruction saturated to them")
    sm.add_argument("--scenario", choices=("road", "on-ramp"), default="road",
                    help="the road of the scenario options, or SUMO's on-ramp: a main road with a zipper merge, IDM "
                         "drivers entering at --main-flow and --ramp-flow, every tenth main driver guided by the "
                         "open road's design (--engine sumo)")
    sm.add_argument("--main-flow", type=positive, default=2000.0, help="on-ramp: vehicles per hour on the main road")
    sm.add_argument("--ramp-flow", type=positive, default=700.0, help="on-ramp: vehicles per hour on the ramp")
    sm.add_argument("--json", action="store_true",
                    help="one JSON object: engine, verdict, speed_spread (largest minus smallest velocity over the "
                         "last 60 s, m/s), growth_rate (1/s), per run too")


def _answer(sim, args) -> str:
    """The plain sentence first: what the runs did."""
    runs = len(sim.converged)
    held = "without guidance" if args.uncontrolled else f"with the instruction held for {args.hold:g} s"
    return (f"{held.capitalize()}, {int(sim.converged.sum())} of {runs} runs converged to the equilibrium and "
            f"{int(sim.collided.sum())} collided within {args.horizon:g} s ({sim.verdict.label}).")


def _run(road, K, args, open_road: bool, head: dict):
    """The runs of `traffic simulate` in the engine asked for."""
    if args.engine == "sumo":
        return simulate_sumo(road, K, args.hold, trajectories=args.trajectories, horizon=args.horizon, seed=args.seed,
                             settle=0.0, diverge=0.0, record_every=0.5, perturbation=args.perturbation,
                             car_following=args.car_following,
                             safe_speed=args.safe_speed, quantum=args.quantum, accel_bounds=args.accel_bounds,
                             **head)
    return simulate(road, K, args.hold, trajectories=args.trajectories, horizon=args.horizon, seed=args.seed,
                    settle=0.0, diverge=0.0, record_every=0.1 if open_road else 0.25,
                    perturbation=args.perturbation, quantum=args.quantum, accel_bounds=args.accel_bounds, **head)


def run(args) -> int:
    """Carry the subcommand out; the exit status."""
    plt = _figures()
    from ..plots import time_space, time_velocity

    folder = pathlib.Path(args.out).resolve().parent
    if not folder.is_dir():  # before the run, not after it
        raise InvalidValueError(f"--out {args.out}: the folder {folder} does not exist")
    if args.scenario == "on-ramp":
        return _onramp(args)
    road = _road(args, action_step=True)
    K = None if args.uncontrolled else road.h2_controller(args.gamma_s, args.gamma_v, args.gamma_u, args.k_mult,
                                                          convention=args.convention)
    open_road = not road.closed
    if args.head_brake is not None and not open_road:
        raise InvalidValueError("--head-brake is for the open road (--road open)")
    if args.engine != "sumo" and (args.car_following != "IDM" or args.safe_speed):
        raise InvalidValueError("--car-following and --safe-speed are SUMO's: add --engine sumo")
    head = {"head": args.head_brake} if open_road else {}
    with stage("simulating the uncontrolled road ..." if K is None else f"simulating hold {args.hold} s ...",
               "simulated", quiet(args)) as t0:
        sim = _run(road, K, args, open_road, head)
    if args.json:
        print_json(_json(sim, args, time.perf_counter() - t0))
        return 0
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



def _json(sim, args, seconds: float) -> dict:
    spread, rate = sim.speed_spread, sim.growth_rate

    def most(values):
        return max((float(x) for x in values if math.isfinite(x)), default=math.nan)

    return {"engine": sim.engine, "hold": None if args.uncontrolled else sim.hold, "trajectories": len(sim.verdicts),
            "verdict": sim.verdict.label, "verdicts": [v.label for v in sim.verdicts],
            "action_step": args.action_step, "quantum": args.quantum, "converged": int(sim.converged.sum()),
            "collided": int(sim.collided.sum()),
            "speed_spread": most(spread), "speed_spreads": [float(x) for x in spread],
            "growth_rate": most(rate), "growth_rates": [float(x) for x in rate], "seconds": round(seconds, 2)}


def _onramp(args) -> int:
    """simulate --scenario on-ramp: one run in SUMO, guided (or not), its spread and its time-space figure."""
    from ..idm import IDM
    from ..onramp import simulate_onramp

    if args.engine != "sumo":
        raise InvalidValueError("--scenario on-ramp runs in SUMO: add --engine sumo")
    road = _road(args, action_step=True)
    model = road.drivers[0]
    if not (road.homogeneous and isinstance(model, IDM)):
        raise InvalidValueError("the on-ramp's drivers are SUMO's IDM drivers, one model for all: give --model idm "
                                "or --preset sugiyama|stern (without --driver-spread)")
    plt = _figures()
    folder = pathlib.Path(args.out).resolve().parent
    if not folder.is_dir():
        raise InvalidValueError(f"--out {args.out}: the folder {folder} does not exist")
    bounds = args.accel_bounds  # None: the drivers' own (-b, a)
    with stage("simulating the on-ramp in SUMO ...", "simulated", quiet(args)) as t0:
        run = simulate_onramp(model, args.hold, guided=not args.uncontrolled, main_flow=args.main_flow,
                              ramp_flow=args.ramp_flow, horizon=args.horizon, action_step=args.action_step,
                              accel_bounds=bounds, seed=args.seed)
    out = {"engine": "sumo", "scenario": "on-ramp", "hold": None if args.uncontrolled else args.hold,
           "guided": run.guided, "speed_spread": run.speed_spread, "speed_std": run.speed_std, "inserted": run.inserted,
           "guided_count": run.guided_count, "collisions": run.collisions, "main_flow": args.main_flow,
           "ramp_flow": args.ramp_flow, "seconds": round(time.perf_counter() - t0, 2)}
    if args.json:
        print_json(out)
        return 0
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    t = np.broadcast_to(run.times[:, None], run.positions.shape)
    dots = ax.scatter(t.ravel(), run.positions.ravel(), c=run.speeds.ravel(), s=1, cmap="viridis")
    ax.axhline(UPSTREAM, color="0.3", lw=0.8, ls="--")
    ax.set(xlabel="time (s)", ylabel="position on the main road (m); dashed: the merge",
           title="on-ramp in SUMO, " + ("unguided" if args.uncontrolled else f"guided, hold {args.hold:g} s"))
    fig.colorbar(dots, ax=ax, label="speed (m/s)")
    fig.savefig(args.out, dpi=120)
    print(f"{'Unguided' if args.uncontrolled else 'Guided'}, the speeds on the {MEASURED:g} m after the merge spread "
          f"by {run.speed_spread:.3g} m/s over the last 60 s; {run.collisions} collisions.")
    print(run.summary())
    print(f"figure written to {args.out}")
    return 0
