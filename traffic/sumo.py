"""Eclipse SUMO as a second simulator of the guided ring (the ``sumo`` extra: ``pip install ".[sumo]"``).

:func:`simulate_sumo` runs the same plan as :func:`traffic.simulate` (the
same random starts, instruction times, holds, delays and staggering, the same
verdict rules) in SUMO, through ``libsumo``:

* The ring is a SUMO network built with SUMO's own ``netconvert``: two edges
  of half the circumference each, their lengths set exactly, no internal
  junction lanes, so the lane positions add up to the road's length.
* The human drivers are SUMO's: its ``IDM`` (or ``Krauss``) with the road's
  IDM parameters (``accel = a``, ``decel = b``, ``tau = T``, ``minGap = s0``,
  ``length``, ``maxSpeed = v0``, ``delta``), no speed deviation, deciding every
  `action_step` seconds (SUMO's ``actionStepLength``; the road's
  ``action_step`` by default). What they do then was measured: at an action
  point a driver's IDM acceleration of the current state (one of its
  sub-steps at SUMO's step 0.1 s), held constant until the next point, every
  driver deciding at the same steps from their common insertion at 0; the
  guided vehicle's speed, set every step, is not held. Our simulator does
  the same (:mod:`traffic.simulate`).
* Each guided vehicle's instruction ``u = -K x(t_k)`` is computed by our
  controller from SUMO's state and held; its speed is set every step through
  ``vehicle.setSpeed`` with SUMO's own checks off (speed mode 0; `safe_speed`
  keeps them, the analogue of our emergency brake), integrated as
  ours (``v + u dt``, never below 0; the IDM has no velocity to relax to, so
  the guidance sets the acceleration).
* A collision is a physical overlap (``collision.mingap-factor`` 0), as in
  our simulator; the run stops there.

What differs from :func:`traffic.simulate`, and why the trajectories of the
same drivers part (measured by the ``sumo`` study): SUMO moves a vehicle with
the mean of its old and new speed (measured: ``x += (v(t) + v(t+dt)) dt / 2``;
our Euler uses the old), its drivers
never brake harder than their ``decel`` unless a collision is imminent (its
safe-speed cap), and its step is 0.1 s here against our 0.01 s. Emergency
braking and magnitude errors are ours alone and not emulated.
"""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sampledata.errors import InvalidValueError

from ._runs import plan
from .idm import IDM
from .open_road import OpenRoad
from .ring import RingRoad
from .road import Road
from .simulate import Simulation

__all__ = ["simulate_sumo", "sumo_available", "sumo_modules", "CAR_FOLLOWING"]

#: SUMO's car-following models the human drivers may take.
CAR_FOLLOWING = ("IDM", "Krauss")


def sumo_available() -> bool:
    """Whether the ``sumo`` extra (``eclipse-sumo`` and ``libsumo``) is installed.

    Returns
    -------
    bool
    """
    try:
        import libsumo  # noqa: F401
        import sumo  # noqa: F401
    except ImportError:
        return False
    return True


def sumo_modules():
    """``(libsumo, sumo)``, or a clear error naming the extra to install.

    Returns
    -------
    tuple of module
    """
    try:
        import libsumo
        import sumo
    except ImportError:
        raise InvalidValueError("the SUMO engine needs Eclipse SUMO: pip install '.[sumo]' (eclipse-sumo, libsumo, "
                                "sumolib)") from None
    return libsumo, sumo


def _network(folder: str, length: float, speed: float, netconvert: str) -> str:
    """A one-lane ring of circumference `length` (m), built by SUMO's netconvert; the network file."""
    radius = length / (2 * math.pi)

    def arc(a0: float, a1: float) -> str:
        return " ".join(f"{radius * math.cos(a):.4f},{radius * math.sin(a):.4f}" for a in np.linspace(a0, a1, 25))

    with open(os.path.join(folder, "ring.nod.xml"), "w") as fh:
        fh.write(f'<nodes><node id="a" x="{radius:.4f}" y="0"/><node id="b" x="{-radius:.4f}" y="0"/></nodes>\n')
    with open(os.path.join(folder, "ring.edg.xml"), "w") as fh:
        fh.write("<edges>\n")
        for name, (a0, a1), ends in (("e0", (0.0, math.pi), ("a", "b")), ("e1", (math.pi, 2 * math.pi), ("b", "a"))):
            fh.write(f'  <edge id="{name}" from="{ends[0]}" to="{ends[1]}" numLanes="1" speed="{speed:.3f}" '
                     f'length="{length / 2!r}" shape="{arc(a0, a1)}"/>\n')
        fh.write("</edges>\n")
    net = os.path.join(folder, "ring.net.xml")
    done = subprocess.run([netconvert, "-n", os.path.join(folder, "ring.nod.xml"), "-e",
                           os.path.join(folder, "ring.edg.xml"), "-o", net, "--no-internal-links", "true",
                           "--no-turnarounds", "true"], capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        raise RuntimeError(f"netconvert failed ({done.returncode}): {done.stderr[-500:]}")
    return net


def _straight(folder: str, length: float, speed: float, netconvert: str) -> str:
    """A one-lane straight road of `length` (m) from x = 0, built by netconvert; the network file."""
    with open(os.path.join(folder, "line.nod.xml"), "w") as fh:
        fh.write(f'<nodes><node id="a" x="0" y="0"/><node id="b" x="{length:.3f}" y="0"/></nodes>\n')
    with open(os.path.join(folder, "line.edg.xml"), "w") as fh:
        fh.write(f'<edges><edge id="e0" from="a" to="b" numLanes="1" speed="{speed:.3f}"/></edges>\n')
    net = os.path.join(folder, "line.net.xml")
    done = subprocess.run([netconvert, "-n", os.path.join(folder, "line.nod.xml"), "-e",
                           os.path.join(folder, "line.edg.xml"), "-o", net, "--no-internal-links", "true",
                           "--no-turnarounds", "true"], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"netconvert failed ({done.returncode}): {done.stderr[-500:]}")
    return net


def _vtypes(road: Road, car_following: str, action_step: float) -> list[str]:
    """One SUMO vType per distinct driver (the IDM's parameters in SUMO's names)."""
    out = []
    for k, d in enumerate(dict.fromkeys(_idm(road))):
        model = f'carFollowModel="{car_following}"'
        extra = f' delta="{d.delta!r}"' if car_following == "IDM" else ' sigma="0"'
        out.append(f'<vType id="t{k}" {model} accel="{d.a!r}" decel="{d.b!r}" emergencyDecel="9" tau="{d.T!r}" '
                   f'minGap="{d.s0!r}" length="{d.length!r}" maxSpeed="{d.v0!r}" speedFactor="1" speedDev="0" '
                   f'actionStepLength="{action_step!r}"{extra}/>')
    return out


def _idm(road: Road) -> list[IDM]:
    """The road's drivers, every one an IDM (checked by :func:`_check`)."""
    return [d for d in road.drivers if isinstance(d, IDM)]


def _check(road: Any, car_following: str, action_step: float | None, dt: float) -> float:
    if not isinstance(road, (RingRoad, OpenRoad)):
        raise InvalidValueError(f"the SUMO engine runs a RingRoad or an OpenRoad; got {type(road).__name__}")
    if car_following not in CAR_FOLLOWING:
        raise InvalidValueError(f"car_following must be one of {CAR_FOLLOWING}; got {car_following!r}")
    others = sorted({type(d).__name__ for d in road.drivers if not isinstance(d, IDM)})
    if others:
        raise InvalidValueError(f"SUMO's drivers are IDM drivers with the road's parameters; the road has {others} "
                                "drivers (build it with model=traffic.IDM())")
    if not (isinstance(dt, (int, float)) and 0 < dt <= 1):
        raise InvalidValueError(f"dt must be a SUMO step length in (0, 1] s; got {dt!r}")
    if action_step is not None and road.action_step is not None and not math.isclose(action_step, road.action_step):
        raise InvalidValueError(f"action_step={action_step!r} differs from the road's action_step="
                                f"{road.action_step:g}; give one of them")
    action_step = road.action_step if action_step is None else action_step
    step = dt if action_step is None else float(action_step)
    if not (step > 0 and math.isfinite(step)) or abs(step / dt - round(step / dt)) > 1e-9:
        raise InvalidValueError(f"action_step must be a positive multiple of dt={dt:g} s; got {action_step!r}")
    return step


def simulate_sumo(
    road: Road,
    K: ArrayLike | None,
    hold: float | Any,
    *,
    trajectories: int = 1,
    horizon: float = 300.0,
    dt: float = 0.1,
    seed: int = 0,
    record_every: float | None = 1.0,
    tol: float = 0.01,
    settle: float = 1e-4,
    diverge: float = 10.0,
    reaction_delay: float | Any = 0.0,
    perturbation: tuple[float, float] | None = None,
    offsets: ArrayLike | None = None,
    start: ArrayLike | None = None,
    action_step: float | None = None,
    car_following: str = "IDM",
    safe_speed: bool = False,
    head: Any = None,
    quantum: float | None = None,
    accel_bounds: tuple[float, float] | None = None,
) -> Simulation:
    """Simulate the guided ring in Eclipse SUMO, the instruction held for `hold` s (module notes).

    Parameters
    ----------
    road : RingRoad or OpenRoad
        IDM drivers (:class:`traffic.IDM`, one or one per vehicle); the open
        road is a straight SUMO road behind a head vehicle.
    K : array_like, shape (ninputs, 2n), or None
        The gain of ``u = -K x(t_k)``; None: every vehicle a SUMO driver.
    hold : float, scipy.stats distribution or array_like
        As in :func:`traffic.simulate`.
    trajectories : int, optional
        Runs, each from its own random start (the same starts as :func:`traffic.simulate` with `seed`).
    horizon, dt : float, optional
        Simulated time and SUMO's step length (s).
    seed : int, optional
    record_every : float or None, optional
    tol, settle, diverge : float, optional
        The convergence test and early stops of :func:`traffic.simulate`.
    reaction_delay : float or scipy.stats distribution, optional
    perturbation : (float, float), optional
    offsets : array_like, shape (ninputs,), optional
        Staggered instructions, as in :func:`traffic.simulate`.
    start : array_like, shape (trajectories, 2n), optional
    action_step : float, optional
        The human drivers' decision interval (s), a multiple of `dt` (default:
        the road's :attr:`~traffic.road.Road.action_step`, else `dt`).
    car_following : {"IDM", "Krauss"}, optional
        SUMO's model of the human drivers.
    safe_speed : bool, optional
        Keep SUMO's safe-speed checks on the guided vehicles (speed mode 31:
        an instruction that would run into the leader is overridden, SUMO's
        analogue of our emergency brake); off by default, the instruction acts
        as given and may collide.
    head : HeadBrake or callable, optional
        The open road's head vehicle, as in :func:`traffic.simulate` (its
        speed set every step, SUMO's checks off); not used on the ring.
    quantum : float, optional
        Rounded instructions, as in :func:`traffic.simulate`.
    accel_bounds : (float, float), optional
        Saturated instructions, as in :func:`traffic.simulate`.

    Returns
    -------
    Simulation
        With ``engine="sumo"``; braking and clipped steps are 0 (not ours to count).
    """
    step = _check(road, car_following, action_step, dt)
    libsumo, sumo = sumo_modules()
    run = plan(road, K, hold, trajectories=trajectories, horizon=horizon, dt=dt, seed=seed,
               record_every=record_every, tol=tol, settle=settle, diverge=diverge, d_nv=0.0, d_v=0.0,
               reaction_delay=reaction_delay, perturbation=perturbation, head=head, offsets=offsets, start=start,
               quantum=quantum, bounds=accel_bounds)
    n, L = road.n, road.length
    T = trajectories
    pos = np.full((T, run.nrec, n), np.nan)
    vel = np.full((T, run.nrec, n), np.nan)
    flags = {name: np.zeros(T, dtype=bool) for name in ("collided", "settled", "diverged")}
    final, window, x0 = np.zeros(T), np.zeros(T), np.zeros(T)
    steps = np.zeros(T, dtype=np.int64)
    types = {d: k for k, d in enumerate(dict.fromkeys(road.drivers))}
    speed = 1.5 * max(d.v0 for d in _idm(road)) + 10.0
    netconvert = os.path.join(sumo.SUMO_HOME, "bin", "netconvert")
    # the open road: the head starts at `start` m, the platoon behind it, and the road outlasts the horizon
    start = L + 50.0
    with tempfile.TemporaryDirectory(prefix="traffic-sumo-") as folder:
        net = (_network(folder, L, speed, netconvert) if run.ring else
               _straight(folder, start + float(np.sum(run.head_v)) * dt + speed * 10.0 + 100.0, speed, netconvert))
        for j in range(T):
            routes = os.path.join(folder, f"run{j}.rou.xml")
            with open(routes, "w") as fh:
                fh.write("<routes>\n" + "\n".join(_vtypes(road, car_following, step)) + "\n")
                if run.ring:
                    laps = int(horizon * 1.5 * max(d.v0 for d in _idm(road)) / L) + 2
                    fh.write(f'<route id="r0" edges="e0 e1" repeat="{laps}"/>\n<route id="r1" edges="e1 e0" '
                             f'repeat="{laps}"/>\n')
                else:
                    fh.write('<route id="r0" edges="e0"/>\n')
                    fh.write(f'<vehicle id="head" type="t0" route="r0" depart="0" departPos="{start!r}" '
                             f'departSpeed="{float(run.head_v[0])!r}" departLane="0" insertionChecks="none"/>\n')
                for i in range(n):
                    q = float(run.p0[j, i]) % L if run.ring else start + float(run.p0[j, i])
                    edge = 0 if not run.ring or q < L / 2 else 1
                    fh.write(f'<vehicle id="v{i + 1}" type="t{types[road.drivers[i]]}" route="r{edge}" depart="0" '
                             f'departPos="{q - edge * L / 2!r}" departSpeed="{max(0.0, float(run.v0[j, i]))!r}" '
                             'departLane="0" insertionChecks="none"/>\n')
                fh.write("</routes>\n")
            libsumo.start(["sumo", "-n", net, "-r", routes, "--step-length", repr(float(dt)), "--no-step-log", "true",
                           "--no-warnings", "true", "--collision.action", "warn", "--collision.mingap-factor", "0",
                           "--begin", "0", "--seed", str(seed)])
            try:
                _one(libsumo, run, j, pos, vel, flags, final, window, x0, steps, 31 if safe_speed else 0,
                     None if run.ring else start)
            finally:
                libsumo.close()
    return Simulation.of(run, pos, vel, flags["collided"], flags["settled"], flags["diverged"], final, window, x0,
                         steps, np.zeros(T, dtype=np.int64), np.zeros(T, dtype=np.int64), engine="sumo")


def _one(ls, run, j, pos, vel, flags, final, window, x0, steps, speed_mode: int, start: float | None) -> None:
    """Trajectory `j` in the SUMO instance started: our kernel's loop, SUMO moving the vehicles.

    `start` is the open road's head position at 0 (None on the ring): positions are ours, the head at 0 m.
    """
    road = run.road
    n, L, dt = road.n, road.length, run.dt
    ids = [f"v{i + 1}" for i in range(n)]
    ls.simulationStep()  # inserts every vehicle where it starts: our time 0
    guided = [g - 1 for g in road.guided]
    if run.controlled:
        for g in guided:
            ls.vehicle.setSpeedMode(ids[g], speed_mode)
    if start is not None:
        ls.vehicle.setSpeedMode("head", 0)  # the head's speed profile as given, SUMO's checks off
    s_star, v_star = np.asarray(road.spacings, dtype=float), run.v_star
    m = len(guided)
    u_hist = np.zeros((run.updates.shape[1], m))
    acting = np.full(m, -1)
    computed, k, norm = 0, 0, 0.0
    while k < run.nsteps:
        p, v = _state(ls, ids, run.p0[j])
        first = p[-1] + L if start is None else ls.vehicle.getDistance("head")
        s = np.concatenate([[first - p[0]], p[:-1] - p[1:]])
        if start is not None:  # the speed the head reaches at the next step
            ls.vehicle.setSpeed("head", float(run.head_v[min(k + 1, run.head_v.size - 1)]))
        norm = math.sqrt(float(np.sum((s - s_star) ** 2 + (v - v_star) ** 2)))
        if k == 0:
            x0[j] = norm
        if k % run.hold_steps == 0 and k // run.hold_steps < run.sampled.shape[1]:
            run.sampled[j, k // run.hold_steps] = norm
        if k >= run.window_start:
            window[j] = max(window[j], norm)
        if run.rec and k % run.rec == 0 and k // run.rec < pos.shape[1]:
            pos[j, k // run.rec], vel[j, k // run.rec] = p, v
        if run.settle > 0 and norm <= run.settle * x0[j]:
            flags["settled"][j] = True
            break
        if run.diverge > 0 and norm >= run.diverge * x0[j]:
            flags["diverged"][j] = True
            break
        if run.controlled:
            x = np.empty(2 * n)
            x[0::2], x[1::2] = s - s_star, v - v_star
            while computed < run.updates.shape[1] and k == run.updates[j, computed]:
                for c in range(m):
                    if run.channels[j, computed] < 0 or run.channels[j, computed] == c:
                        u = -float(run.K[c] @ x)
                        u = run.quantum * math.floor(u / run.quantum + 0.5) if run.quantum else u
                        u_hist[computed, c] = min(max(u, run.bounds[0]), run.bounds[1])
                computed += 1
            for c, g in enumerate(guided):
                for e in range(computed - 1, acting[c], -1):
                    if run.acts[j, e] <= k and (run.channels[j, e] < 0 or run.channels[j, e] == c):
                        acting[c] = e
                        break
                u = u_hist[acting[c], c] if acting[c] >= 0 else 0.0
                # acceleration guidance: the IDM has no velocity to relax to (the road refuses the other)
                ls.vehicle.setSpeed(ids[g], max(0.0, v[g] + u * dt))
        ls.simulationStep()
        k += 1
        if ls.simulation.getCollidingVehiclesNumber() > 0:
            flags["collided"][j] = True
            break
    if run.rec and k == run.nsteps and k % run.rec == 0 and k // run.rec < pos.shape[1]:
        pos[j, k // run.rec], vel[j, k // run.rec] = _state(ls, ids, run.p0[j])
    final[j] = norm
    steps[j] = k


def _state(ls, ids, p0):
    """Positions unwrapped as ours (the start plus the distance driven) and velocities."""
    return (p0 + np.array([ls.vehicle.getDistance(x) for x in ids]),
            np.array([ls.vehicle.getSpeed(x) for x in ids]))
