"""What every subcommand shares: the parent parsers (scenario, controller, study output), the road, the messages."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import inspect
import json
import sys
import threading
import time
from typing import Iterator

from ..fvdm import FVDM
from ..idm import IDM
from ..ovm import OVM
from ..open_road import OpenRoad
from ..presets import PRESETS
from ..ring import RingRoad
from ..road import Road
from .._blocks import GUIDANCE
from .._runs import accel_bounds as checked_bounds
from ..drivers import random_drivers
from ..scenarios import HeadBrake
from ..simulate import simulate
from ..simulated_limit import SEARCH_UPPER
from ..sweep import LINE_EVERY, strict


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



def parents() -> tuple[argparse.ArgumentParser, argparse.ArgumentParser, argparse.ArgumentParser]:
    """The parent parsers ``(scenario, control, study)`` of the subcommands."""
    scenario = argparse.ArgumentParser(add_help=False)
    d = OVM()
    g = scenario.add_argument_group("scenario (defaults: the paper's Table I)")
    g.add_argument("--road", choices=("ring", "open"), default="ring",
                   help="the ring, or an open road behind a head vehicle (spacing L / n)")
    g.add_argument("--n", type=int, default=None, help=f"vehicles on the road (default {_default(RingRoad, 'n')}, or "
                   "the preset's)")
    g.add_argument("--length", type=float, default=None,
                   help=f"ring circumference L (m); on the open road the spacing is L / n (default "
                        f"{_default(RingRoad, 'length'):g}, or the preset's)")
    g.add_argument("--guided", type=_positions, default=str(_default(OpenRoad, "guided")), metavar="I,J,...",
                   help="the guided vehicles' positions, comma-separated (1: on the open road, behind the head)")
    g.add_argument("--preset", choices=sorted(PRESETS), default=None,
                   help="a ring of a real experiment (IDM drivers): sugiyama, 22 vehicles on 230 m (Sugiyama et al. "
                        "2008); stern, 22 on 260 m (Stern et al. 2018); --n, --length, --model given override it")
    g.add_argument("--model", choices=sorted(MODELS), default=None,
                   help="the drivers' car-following model: ovm (the paper's, the default), idm (Treiber's "
                        "Intelligent Driver Model), fvdm (Jiang's full velocity difference model)")
    g.add_argument("--driver-spread", type=float, default=0.0,
                   help="drivers who differ: each parameter of each driver uniform within this relative spread "
                        "of the one given (a population drawn with --seed)")
    for name in ("alpha", "beta", "s_st", "s_go", "v_max"):
        g.add_argument("--" + name.replace("_", "-"), type=float, default=getattr(d, name), dest=name,
                       help=_PARAMETER_HELP[name])
    for key, kind in MODELS.items():
        if kind is OVM:
            continue
        for f in dataclasses.fields(kind):
            g.add_argument(f"--{key}-{f.name.replace('_', '-')}", type=float, default=None, dest=f"{key}_{f.name}",
                           help=f"{kind.__name__} {f.name} ({kind.UNITS[f.name]}; default {f.default:g}; with "
                                f"--model {key})")
    g.add_argument("--guidance", choices=GUIDANCE, default=_default(RingRoad, "guidance"),
                   help="what the instruction sets: the acceleration, or a velocity the driver tracks")
    g.add_argument("--action-step", type=positive, default=None, metavar="T",
                   help="the human drivers decide every T s and hold their acceleration in between (SUMO's "
                        "actionStepLength; a multiple of the simulator's step); hold-limit, simulate and safety take "
                        "it (default: they react continuously)")
    g.add_argument("--trajectories", type=int, default=_default(simulate, "trajectories"),
                   help="simulated runs per hold, each from its own random initial perturbation")
    g.add_argument("--seed", type=int, default=_default(simulate, "seed"),
                   help="seed of the random initial perturbations (and of the drivers, with --driver-spread)")
    scenario.add_argument("--quiet", action="store_true",
                          help="no progress lines on stderr (they are printed whether or not it is a terminal)")
    control = argparse.ArgumentParser(add_help=False)
    c = control.add_argument_group("H2 controller")
    h2 = RingRoad.h2_controller
    for name in ("gamma_s", "gamma_v", "gamma_u", "k_mult"):
        c.add_argument("--" + name.replace("_", "-"), type=float, default=_default(h2, name), dest=name,
                       help=_PARAMETER_HELP[name])
    c.add_argument("--convention", choices=("code", "text"), default=_default(h2, "convention"),
                   help="H2 weights: 'code' Q = diag(gamma) (reproduces the paper), 'text' Q^(1/2) = diag(gamma)")
    study = argparse.ArgumentParser(add_help=False)
    s = study.add_argument_group("study output")
    s.add_argument("--out", default="study", help="directory for the rows (JSON lines, resumed) and the figure")
    s.add_argument("--horizon", type=float, default=_default(simulate, "horizon"), help="simulated time per run (s)")
    add_parallel(s)
    return scenario, control, study


def refuse_unused(args, names, what: str) -> None:
    """An option the command does not use, given a value of its own, is an error before any work starts."""
    scenario, _, study = parents()
    defaults = vars(scenario.parse_args([])) | vars(study.parse_args([]))
    for name in names:
        if getattr(args, name, defaults[name]) != defaults[name]:
            raise ValueError(f"--{name.replace('_', '-')} has no effect on {what}; leave it out")


#: The --model choices.
MODELS: dict[str, type[OVM] | type[IDM] | type[FVDM]] = {"ovm": OVM, "idm": IDM, "fvdm": FVDM}


def resolve_scenario(args) -> None:
    """Fill in what a preset gives (or the defaults): n, length and the model's name, before any work."""
    if not hasattr(args, "model"):
        return
    chosen = PRESETS[args.preset] if args.preset else None
    if args.n is None:
        args.n = chosen.n if chosen else _default(RingRoad, "n")
    if args.length is None:
        args.length = chosen.length if chosen else _default(RingRoad, "length")
    if args.model is None:
        args.model = next(k for k, kind in MODELS.items() if type(chosen.model) is kind) if chosen else "ovm"
    d = OVM()
    for key in MODELS:
        if key == args.model:
            continue
        names = [f.name for f in dataclasses.fields(MODELS[key])]
        given = ([n for n in names if getattr(args, n) != getattr(d, n)] if key == "ovm"
                 else [n for n in names if getattr(args, f"{key}_{n}") is not None])
        if given:
            flag = "--" + (given[0] if key == "ovm" else f"{key}-{given[0]}").replace("_", "-")
            raise ValueError(f"{flag} is a parameter of the {MODELS[key].__name__} drivers; the drivers are "
                             f"{MODELS[args.model].__name__} (add --model {key})")


def driver_model(args):
    """The drivers' model the options give (:func:`resolve_scenario` first)."""
    if args.model == "ovm":
        return OVM(args.alpha, args.beta, args.s_st, args.s_go, args.v_max)
    kind = MODELS[args.model]
    given = {f.name: getattr(args, f"{args.model}_{f.name}") for f in dataclasses.fields(kind)}
    return kind(**{k: v for k, v in given.items() if v is not None})


def _road(args, *, action_step: bool = False) -> Road:
    """The scenario's road; `action_step` says whether the command takes ``--action-step``."""
    if getattr(args, "action_step", None) is not None and not action_step:
        raise ValueError(f"--action-step is not supported by traffic {args.command} yet (hold-limit, simulate and "
                         "safety take it); leave it out")
    if not 0 <= args.driver_spread < 1:
        raise ValueError(f"--driver-spread must be in [0, 1) (a relative spread); got {args.driver_spread:g}")
    model = driver_model(args)
    drivers = random_drivers(args.n, args.driver_spread, seed=args.seed, model=model) if args.driver_spread else model
    step = getattr(args, "action_step", None)
    if args.road == "open":
        return OpenRoad(args.n, args.length / args.n, args.guided, drivers, args.guidance, action_step=step)
    return RingRoad(args.n, args.length, drivers, args.guidance, args.guided, action_step=step)


def _positions(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected positions I,J,... (integers); got {text!r}") from None


def _where(road: Road) -> str:
    who = ("guided vehicle " if road.ninputs == 1 else "guided vehicles ") + ",".join(map(str, road.guided))
    drivers = "" if road.homogeneous else ", drivers who differ"
    if not road.closed:
        return f"open road, n={road.n} at {road.equilibrium[0]:g} m, {who}{drivers}"
    return f"ring, n={road.n}, L={road.length} m, {who}{drivers}"


def renamed(old: str, new: str, why: str) -> type[argparse.Action]:
    """An option's action that takes its spelling of 0.2, `old`, with a note on stderr (for one release)."""

    class Renamed(argparse.Action):
        def __call__(self, parser, namespace, values, option_string=None):
            if option_string == old:
                print(f"traffic: note: {old} is now {new} ({why})", file=sys.stderr)
            setattr(namespace, self.dest, values)

    return Renamed


def _number(text: str, low: float, strict: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number; got {text!r}") from None
    if not (value > low if strict else value >= low) or value != value:
        raise argparse.ArgumentTypeError(f"expected a number {'>' if strict else '>='} {low:g}; got {text!r}")
    return value


def positive(text: str) -> float:
    """A number > 0 (an option's type: checked as the command line is read, before any work)."""
    return _number(text, 0.0, True)


def nonnegative(text: str) -> float:
    """A number >= 0."""
    return _number(text, 0.0, False)


def _integer(text: str, low: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer; got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}; got {text!r}")
    return value


def count(text: str) -> int:
    """An integer >= 1."""
    return _integer(text, 1)


def add_parallel(group) -> None:
    """``--jobs`` and ``--scheduler``, one definition for the studies and ``reproduce``."""
    group.add_argument("--jobs", type=lambda text: _integer(text, 0), default=0,
                       help="local worker processes for the points (0: every core)")
    group.add_argument("--scheduler", help="a Dask distributed scheduler's address (pip install '.[cluster]')")


def _pair_of_floats(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers A,B; got {text!r}") from None
    if not (a >= 0 and b >= 0):
        raise argparse.ArgumentTypeError(f"expected two numbers >= 0; got {text!r}")
    return a, b


def accel_bounds(text: str) -> tuple[float, float]:
    """``LO,HI`` with ``LO < 0 < HI`` (an option's type: checked as the command line is read)."""
    try:
        return checked_bounds(tuple(float(v) for v in text.split(",")))  # type: ignore[arg-type]
    except ValueError as exc:  # the API's InvalidValueError among them
        raise argparse.ArgumentTypeError(f"expected LO,HI (m/s^2) with LO < 0 < HI; got {text!r} ({exc})") from None


def _brake(text: str) -> HeadBrake:
    try:
        depth, duration = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected DEPTH,DURATION (m/s, s); got {text!r}") from None
    try:
        return HeadBrake(depth, duration)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def print_json(out: dict) -> None:
    """One JSON object, standard: a value that is not a finite number (nan, inf) is null."""
    print(json.dumps(strict(out, lambda _: None), allow_nan=False))


def _progress(msg: str, quiet: bool) -> float:
    """A progress line on stderr (not with --quiet or --json: a JSON object alone on stdout); its start time."""
    if not quiet:
        print(msg, file=sys.stderr, flush=True)
    return time.perf_counter()


def _done(start: float, what: str, quiet: bool) -> None:
    """The time line of a stage that has ended."""
    _progress(f"  {what} in {time.perf_counter() - start:.1f} s", quiet)


@contextlib.contextmanager
def stage(msg: str, done: str, quiet: bool, estimate: float | None = None) -> Iterator[float]:
    """A stage of a command: its line, a heartbeat every LINE_EVERY s past 5 s while it runs, its time at the end.

    The heartbeat says how long the stage has run and, with an `estimate` (s), about how long is left.
    Yields the stage's start time.
    """
    t0 = _progress(msg, quiet)
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(HEARTBEAT_AFTER if time.perf_counter() - t0 < HEARTBEAT_AFTER else LINE_EVERY):
            spent = time.perf_counter() - t0
            left = "" if estimate is None else (f", about {estimate - spent:.0f} s left by the estimate"
                                                if estimate > spent else ", past the estimate")
            print(f"  ... still running ({spent:.0f} s{left})", file=sys.stderr, flush=True)

    thread = None if quiet else threading.Thread(target=beat, daemon=True)
    if thread is not None:
        thread.start()
    try:
        yield t0
    finally:
        stop.set()
        if thread is not None:
            thread.join()
    _done(t0, done, quiet)


#: Seconds of a stage before its first heartbeat line.
HEARTBEAT_AFTER = 5.0

#: Seconds the certificates of the default 20-vehicle ring (39 states) take on 2 cores, measured with
#: ``traffic hold-limit`` (2.9 s), and how they grow with the states (the LMIs' size cubed).
CERTIFY_SECONDS_39, CERTIFY_POWER = 3.0, 3


def certify_estimate(road: Road) -> float:
    """Seconds a road's certificates take, roughly (:data:`CERTIFY_SECONDS_39`, growing as the cube)."""
    return CERTIFY_SECONDS_39 * (road.plant().nstates / 39) ** CERTIFY_POWER


def warn_size(road: Road, hush: bool) -> None:
    """Before work that takes minutes: a line with its estimate (a large road's certificates)."""
    states = road.plant().nstates
    estimate = certify_estimate(road)
    if estimate >= 60:
        _progress(f"note: {road.n} vehicles ({states} states): the certificates take roughly {estimate / 60:.0f} min "
                  f"(about {CERTIFY_SECONDS_39:g} s at 39 states, growing as the cube; --no-lifted skips the "
                  "slowest where offered)", hush)


def quiet(args) -> bool:
    """Whether progress lines are off: ``--quiet``, or ``--json`` (the object alone)."""
    return bool(getattr(args, "quiet", False) or getattr(args, "json", False))


def _figures():
    """pyplot on the Agg backend: the command only writes files (chosen here, not at import of plots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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
    return (args.n, args.length, args.model, args.guidance, args.guided, args.driver_spread) == (
        20, 400.0, "ovm", "acceleration", (1,), 0.0) and all(
        getattr(args, k) == getattr(d, k) for k in ("alpha", "beta", "s_st", "s_go", "v_max"))


