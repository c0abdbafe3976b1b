"""An on-ramp in Eclipse SUMO: a main road whose merge triggers waves, some of its drivers guided.

The scenario (:func:`simulate_onramp`), built with SUMO's ``netconvert``:

* a one-lane main road, 1500 m up to the merge and 2000 m after it, and a
  300 m on-ramp joining it at a *zipper* merge (the two streams alternate:
  measured, a priority merge leaves the ramp's queue standing and the main
  road free);
* IDM drivers with the road model's parameters entering both at fixed rates
  (vehicles per hour), every driver deciding every `action_step`;
* every `every`-th vehicle of the main stream guided: its instruction is the
  open road's H2 design (:meth:`traffic.OpenRoad.h2_controller` for a
  platoon of `platoon` vehicles at the spacing of the main stream's speed)
  applied to its local platoon, itself and the followers behind it, their
  spacing and velocity errors taken from the local mean speed (the IDM's
  equilibrium spacing at it), held `hold` s and clipped to `accel_bounds`
  (the drivers' own ``(-b, a)`` by default);
  SUMO's safe-speed checks stay on for the guided vehicles, their braking not
  capped at the comfortable deceleration (speed mode 27, :data:`GUIDED_SPEED_MODE`).

The result's ``speed_spread`` is the largest minus the smallest speed of the
vehicles on the first 500 m after the merge over the last 60 s. What is not
claimed: the design is certified for the open road's platoon, not for a
merge; whether it damps the merge's waves is what a run measures.
"""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sampledata.errors import InvalidValueError
from sampledata.results import AnswerKind, Result
from sampledata.validation import as_positive

from ._runs import accel_bounds as checked_bounds
from .idm import IDM
from .open_road import OpenRoad

__all__ = ["OnRampRun", "simulate_onramp", "UPSTREAM", "DOWNSTREAM", "RAMP", "MEASURED"]

#: SUMO's checks on a guided vehicle: safe speed, acceleration, right of way, red lights; not its comfortable
#: deceleration, so that the safe speed may brake harder (with 31 guided vehicles ran into slower leaders, 16-26
#: colliding vehicle-steps in 600 s: the safe speed was capped at ``decel``).
GUIDED_SPEED_MODE = 31 - 4

#: The main road before and after the merge, the ramp, and the stretch after the merge measured (m).
UPSTREAM, DOWNSTREAM, RAMP, MEASURED = 1500.0, 2000.0, 300.0, 500.0


@dataclass(frozen=True, repr=False)
class OnRampRun(Result):
    """One on-ramp run in SUMO (:func:`simulate_onramp`).

    Attributes
    ----------
    guided : bool
        Whether some drivers were guided.
    speed_spread : float
        Largest minus smallest speed on the measured stretch after the merge over the last 60 s (m/s).
    speed_std : float
        The standard deviation of those speeds (m/s): one stopped vehicle sets the spread, not this.
    inserted, guided_count : int
        Vehicles inserted, and of them guided.
    collisions : int
        Vehicle-steps SUMO reported colliding (a physical overlap, ``collision.mingap-factor`` 0, as ours).
    times : ndarray
        Recording times (s).
    positions, speeds : ndarray, shape (ntimes, nvehicles)
        The main road's vehicles (distance along it, m; speed, m/s); nan where a vehicle is not on it.
    horizon, hold, seconds : float
    """

    guided: bool
    speed_spread: float
    speed_std: float
    inserted: int
    guided_count: int
    collisions: int
    times: NDArray[np.float64] = field(repr=False)
    positions: NDArray[np.float64] = field(repr=False)
    speeds: NDArray[np.float64] = field(repr=False)
    horizon: float = 600.0
    hold: float = math.nan
    seconds: float = 0.0

    @property
    def kind(self) -> AnswerKind:
        """Simulated."""
        return AnswerKind.SIMULATED

    def summary(self) -> str:
        """The spread and what ran.

        Returns
        -------
        str
        """
        who = (f"{self.guided_count} of {self.inserted} vehicles guided, hold {self.hold:g} s" if self.guided
               else f"{self.inserted} vehicles, none guided")
        return (f"OnRampRun in SUMO, {self.horizon:g} s ({who}): speed spread {self.speed_spread:.3g} m/s "
                f"(standard deviation {self.speed_std:.3g}) on the {MEASURED:g} m after the merge over the last 60 s; "
                f"{self.collisions} collisions "
                f"({self.seconds:.1f} s)")


def _network(folder: str, netconvert: str, speed: float) -> str:
    with open(os.path.join(folder, "ramp.nod.xml"), "w") as fh:
        fh.write(f'<nodes><node id="a" x="0" y="0"/><node id="m" x="{UPSTREAM:g}" y="0" type="zipper"/>'
                 f'<node id="b" x="{UPSTREAM + DOWNSTREAM:g}" y="0"/>'
                 f'<node id="r" x="{UPSTREAM - RAMP * 0.97:g}" y="{-RAMP * 0.24:g}"/></nodes>\n')
    with open(os.path.join(folder, "ramp.edg.xml"), "w") as fh:
        fh.write(f'<edges><edge id="up" from="a" to="m" numLanes="1" speed="{speed:.3f}" priority="2"/>'
                 f'<edge id="down" from="m" to="b" numLanes="1" speed="{speed:.3f}" priority="2"/>'
                 f'<edge id="ramp" from="r" to="m" numLanes="1" speed="{speed:.3f}" priority="1"/></edges>\n')
    net = os.path.join(folder, "ramp.net.xml")
    done = subprocess.run([netconvert, "-n", os.path.join(folder, "ramp.nod.xml"), "-e",
                           os.path.join(folder, "ramp.edg.xml"), "-o", net], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"netconvert failed ({done.returncode}): {done.stderr[-500:]}")
    return net


def simulate_onramp(
    model: IDM | None = None,
    hold: float = 1.0,
    *,
    guided: bool = True,
    main_flow: float = 2000.0,
    ramp_flow: float = 700.0,
    every: int = 10,
    platoon: int = 5,
    horizon: float = 600.0,
    dt: float = 0.1,
    action_step: float | None = None,
    accel_bounds: tuple[float, float] | None = None,
    seed: int = 0,
    record_every: float = 1.0,
) -> OnRampRun:
    """Run the on-ramp in SUMO (module notes).

    Parameters
    ----------
    model : IDM, optional
        The drivers (Treiber's IDM by default).
    hold : float, optional
        The guided drivers' hold (s), a multiple of `dt`.
    guided : bool, optional
        False: every driver human (the unguided run).
    main_flow, ramp_flow : float, optional
        Vehicles per hour entering the main road and the ramp (by default
        together beyond what the merge passes: stop-and-go waves form
        upstream of it and leave it with the traffic).
    every : int, optional
        Every `every`-th vehicle of the main stream is guided.
    platoon : int, optional
        Vehicles of the design's open road (the guided one and its followers).
    horizon, dt : float, optional
        Simulated time and SUMO's step (s).
    action_step : float, optional
        The human drivers' decision interval (s; default every step).
    accel_bounds : (float, float), optional
        The guided instruction's bounds (m/s^2); by default the drivers' own
        ``(-b, a)``: SUMO's drivers keep a safe gap to a leader that brakes
        no harder than its ``decel``.
    seed : int, optional
        SUMO's seed.
    record_every : float, optional
        Recording interval of the main road's vehicles (s).

    Returns
    -------
    OnRampRun
    """
    from .sumo import sumo_modules

    model = IDM() if model is None else model
    if not isinstance(model, IDM):
        raise InvalidValueError(f"the on-ramp's drivers are SUMO's IDM drivers; got {type(model).__name__} (give "
                                "an IDM)")
    for name, value in (("hold", hold), ("main_flow", main_flow), ("ramp_flow", ramp_flow), ("horizon", horizon),
                        ("dt", dt), ("record_every", record_every)):
        as_positive(value, name)
    if not (isinstance(every, int) and every >= 1 and isinstance(platoon, int) and platoon >= 2):
        raise InvalidValueError(f"every must be an integer >= 1 and platoon >= 2; got {every!r}, {platoon!r}")
    step = dt if action_step is None else as_positive(action_step, "action_step")
    hold_steps, act = round(hold / dt), round(step / dt)
    if abs(hold - hold_steps * dt) > 1e-9 * hold or hold_steps < 1 or abs(step - act * dt) > 1e-9 * step:
        raise InvalidValueError(f"hold and action_step must be positive multiples of dt={dt:g} s; got {hold:g}, "
                                f"{step:g}")
    lo, hi = checked_bounds((-model.b, model.a) if accel_bounds is None else accel_bounds)
    libsumo, sumo = sumo_modules()
    begin = time.perf_counter()
    # the design: the open road's H2 gain for a platoon at the spacing of the main stream's speed
    v_main = _stream_speed(model, main_flow)
    K = OpenRoad(platoon, float(model.equilibrium_spacing(v_main)), model=model).h2_controller()[0]
    vtype = (f'carFollowModel="IDM" accel="{model.a!r}" decel="{model.b!r}" emergencyDecel="9" tau="{model.T!r}" '
             f'minGap="{model.s0!r}" length="{model.length!r}" maxSpeed="{model.v0!r}" speedFactor="1" '
             f'speedDev="0" delta="{model.delta!r}" actionStepLength="{step!r}"')
    share = main_flow / every if guided else 0.0
    nrec = int(horizon / record_every) + 1
    with tempfile.TemporaryDirectory(prefix="traffic-onramp-") as folder:
        net = _network(folder, os.path.join(sumo.SUMO_HOME, "bin", "netconvert"), 1.2 * model.v0)
        routes = os.path.join(folder, "ramp.rou.xml")
        with open(routes, "w") as fh:
            fh.write(f'<routes><vType id="h" {vtype}/><vType id="g" {vtype}/>'
                     '<route id="main" edges="up down"/><route id="on" edges="ramp down"/>'
                     f'<flow id="m" type="h" route="main" begin="0" end="{horizon!r}" '
                     f'vehsPerHour="{main_flow - share!r}" departSpeed="desired" departLane="0"/>'
                     f'<flow id="r" type="h" route="on" begin="0" end="{horizon!r}" vehsPerHour="{ramp_flow!r}" '
                     'departSpeed="desired" departLane="0"/>')
            if guided:
                fh.write(f'<flow id="g" type="g" route="main" begin="0" end="{horizon!r}" vehsPerHour="{share!r}" '
                         'departSpeed="desired" departLane="0"/>')
            fh.write("</routes>\n")
        libsumo.start(["sumo", "-n", net, "-r", routes, "--step-length", repr(float(dt)), "--no-step-log", "true",
                       "--no-warnings", "true", "--collision.action", "warn", "--collision.mingap-factor", "0",
                       "--seed", str(seed)])
        try:
            out = _run(libsumo, model, K, platoon, hold_steps, (lo, hi), horizon, dt, record_every, nrec)
        finally:
            libsumo.close()
    spread, std, inserted, count, hits, times, pos, vel = out
    return OnRampRun(guided, spread, std, inserted, count, hits, times, pos, vel, horizon,
                     hold if guided else math.nan, time.perf_counter() - begin)


def _stream_speed(model: IDM, flow: float) -> float:
    """The fastest IDM equilibrium speed carrying `flow` vehicles per hour (the capacity's speed above it)."""
    v = np.linspace(0.5, 0.999 * model.v0, 600)
    q = 3600.0 * v / model.equilibrium_spacing(v)
    carried = v[q >= flow]
    return float(carried.max() if carried.size else v[int(np.argmax(q))])


def _run(ls, model, K, platoon, hold_steps, bounds, horizon, dt, record_every, nrec):
    """The run's loop: guided instructions at their updates, speeds set every step, the records and the spread."""
    steps = int(round(horizon / dt))
    rec = max(1, int(round(record_every / dt)))
    index = {}  # a column of the records per vehicle seen on the main road
    pos = np.full((nrec, 4096), np.nan)
    vel = np.full((nrec, 4096), np.nan)
    u = {}  # each guided vehicle's held instruction
    lo, hi, last_min = bounds[0], bounds[1], horizon - 60.0
    guided_ids, hits, spread_lo, spread_hi, inserted = set(), 0, math.inf, -math.inf, 0
    measured = []  # the speeds on the measured stretch over the last 60 s
    for k in range(steps):
        ls.simulationStep()
        t = (k + 1) * dt
        hits += ls.simulation.getCollidingVehiclesNumber()
        departed = ls.simulation.getDepartedIDList()
        inserted += len(departed)
        for vid in departed:
            if vid.startswith("g"):
                guided_ids.add(vid)
                ls.vehicle.setSpeedMode(vid, GUIDED_SPEED_MODE)
        present = [g for g in ls.vehicle.getIDList() if g in guided_ids]
        if k % hold_steps == 0:
            for g in present:
                u[g] = _instruction(ls, g, model, K, platoon, lo, hi)
        for g in present:
            ls.vehicle.setSpeed(g, max(0.0, ls.vehicle.getSpeed(g) + u.get(g, 0.0) * dt))
        if t >= last_min:
            for vid in ls.edge.getLastStepVehicleIDs("down"):
                if ls.vehicle.getLanePosition(vid) <= MEASURED:
                    v = ls.vehicle.getSpeed(vid)
                    spread_lo, spread_hi = min(spread_lo, v), max(spread_hi, v)
                    measured.append(v)
        if (k + 1) % rec == 0 and (k + 1) // rec < nrec:
            r = (k + 1) // rec
            for edge, offset in (("up", 0.0), ("down", UPSTREAM)):
                for vid in ls.edge.getLastStepVehicleIDs(edge):
                    if vid not in index:
                        if len(index) >= pos.shape[1]:
                            continue
                        index[vid] = len(index)
                    pos[r, index[vid]] = offset + ls.vehicle.getLanePosition(vid)
                    vel[r, index[vid]] = ls.vehicle.getSpeed(vid)
    used = len(index)
    spread = spread_hi - spread_lo if math.isfinite(spread_lo) else math.nan
    times = np.arange(nrec) * record_every
    std = float(np.std(measured)) if measured else math.nan
    return float(spread), std, inserted, len(guided_ids), int(hits), times, pos[:, :used], vel[:, :used]


def _instruction(ls, g, model, K, platoon, lo, hi) -> float:
    """The design's instruction for guided vehicle `g` from its local platoon (module notes)."""
    lead = ls.vehicle.getLeader(g, 250.0)
    if not lead or not lead[0]:
        return 0.0
    chain, gaps = [g], [lead[1] + model.s0]
    while len(chain) < platoon:
        follower = ls.vehicle.getFollower(chain[-1], 250.0)
        if not follower or not follower[0]:
            break
        chain.append(follower[0])
        gaps.append(follower[1] + model.s0)
    speeds = np.array([ls.vehicle.getSpeed(v) for v in chain])
    v_star = float(np.mean(np.append(speeds, ls.vehicle.getSpeed(lead[0]))))
    s_star = float(model.equilibrium_spacing(min(v_star, 0.999 * model.v0)))
    x = np.zeros(2 * platoon)
    x[0:2 * len(chain):2] = np.array(gaps) + model.length - s_star
    x[1:2 * len(chain):2] = speeds - v_star
    return float(np.clip(-K @ x, lo, hi))
