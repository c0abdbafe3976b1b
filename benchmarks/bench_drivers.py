"""Issue 44's speed goals, against plain code in the same run: drivers who decide every T s, SUMO's open road.

    python benchmarks/bench_drivers.py

Lines:

* ``traffic hold-limit --preset sugiyama --action-step T --no-simulation``
  (in process), T = 0.5 and 1 s (the issue asks at most 30 s at T = 1);
* the exact periodic hyperperiod map, ours (one exponential per distinct gap)
  against a plain product of one ``scipy.linalg.expm`` of the held flow per
  0.01 s step, and their spectral radii (they must agree);
* a 300 s open-road run of 10 IDM drivers in SUMO against ours.
"""

from __future__ import annotations

import contextlib
import io
import warnings

import numpy as np
import scipy.linalg

import sampledata as sd
import traffic
from bench_core import timed
from traffic.cli import main as traffic_main
from traffic.presets import preset
from traffic.sumo import simulate_sumo


def plain_radius(loop: sd.MultirateLoop) -> float:
    """The hyperperiod map from one held-flow exponential per grid step, every update applied where due."""
    n, N = loop.system.nstates, loop.nstates
    Abar = np.zeros((N, N))
    Abar[:n, :n], Abar[:n, n:] = loop.A, loop.B
    ticks = [(round(T / loop.step), round(o / loop.step)) for T, o in zip(loop.periods, loop.phases)]
    L = int(np.lcm.reduce([t for t, _ in ticks]))
    M = np.eye(N)
    for k in range(L):
        J = np.eye(N)
        for i, (period, phase) in enumerate(ticks):
            if (k - phase) % period == 0:
                for j in loop.groups[i]:
                    J[n + j] = 0.0
                    J[n + j, :n] = -loop.K[j]
        M = scipy.linalg.expm(Abar * loop.step) @ J @ M
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def main() -> None:
    warnings.simplefilter("ignore")
    for T in (0.5, 1.0):
        argv = ["hold-limit", "--preset", "sugiyama", "--action-step", str(T), "--no-simulation", "--json", "--quiet"]
        with contextlib.redirect_stdout(io.StringIO()) as out:
            _, seconds = timed(traffic_main, argv)
        print(f"hold-limit --action-step {T:g} --no-simulation: {seconds:6.1f} s   {out.getvalue().strip()[:160]}")
    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    loop = ring.with_action_step(1.0).multirate_loop(K, 1.73, step=0.01)
    ours, t_ours = timed(loop.spectral_radius)
    plain, t_plain = timed(plain_radius, loop)
    print(f"hyperperiod map (T = 1 s, hold 1.73 s, {loop.hyperperiod:g} s): ours {t_ours * 1e3:7.1f} ms "
          f"rho {ours:.10f}; plain per-step product {t_plain * 1e3:8.1f} ms rho {plain:.10f}; "
          f"ratio {t_plain / t_ours:.0f}x")
    road = traffic.OpenRoad(10, 30.0, model=traffic.IDM())
    K = road.h2_controller()
    _, t_sumo = timed(simulate_sumo, road, K, 1.0, trajectories=1, horizon=300.0, settle=0.0)
    _, t_numba = timed(traffic.simulate, road, K, 1.0, trajectories=1, horizon=300.0, settle=0.0)
    print(f"open road in SUMO, 10 IDM drivers, 300 s: {t_sumo:.2f} s (ours {t_numba:.2f} s)")


if __name__ == "__main__":
    main()
