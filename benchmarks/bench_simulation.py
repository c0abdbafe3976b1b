"""Speed of the nonlinear ring simulation and the simulation hold limit, in one process.

    python benchmarks/bench_simulation.py [--quick]

Baseline: a plain numpy loop vectorised over the 50 trajectories, same model
(forward Euler, emergency braking, non-negative speed), no early stop,
searched by bisection on [0, 10] at 0.01 s.
"""

from __future__ import annotations

import argparse
import math
import warnings

import numpy as np

import traffic
from bench_core import timed


def plain_simulate(ring, K, hold, trajectories=50, horizon=300.0, dt=0.01, seed=0, tol=0.01):
    n, L = ring.n, ring.length
    s_star, v_star = ring.equilibrium
    ovm = ring.ovm
    rng = np.random.default_rng(seed)
    p = -np.arange(n) * s_star + rng.uniform(-7.5, 7.5, size=(trajectories, n))
    v = v_star + rng.uniform(-4.5, 4.5, size=(trajectories, n))
    Kv = K[0]
    steps, hold_steps = int(round(horizon / dt)), int(round(hold / dt))
    window = np.zeros(trajectories)
    x0 = None
    collided = np.zeros(trajectories, bool)
    for k in range(steps):
        s = np.roll(p, 1, axis=1) - p
        s[:, 0] += L
        lead = np.roll(v, 1, axis=1)
        x = np.empty((trajectories, 2 * n))
        x[:, 0::2], x[:, 1::2] = s - s_star, v - v_star
        norm = np.linalg.norm(x, axis=1)
        if k == 0:
            x0 = norm
        if k >= 0.9 * steps:
            window = np.maximum(window, norm)
        if k % hold_steps == 0:
            u = -x @ Kv
        a = ovm.alpha * (ovm.V(s) - v) + ovm.beta * (lead - v)
        a[:, 0] = u
        brake = (v > lead) & ((s <= 0.5) | (v**2 - lead**2 >= 10.0 * (s - 0.5)))
        a[brake] = -5.0
        p = p + v * dt
        v = np.maximum(v + a * dt, 0.0)
        s = np.roll(p, 1, axis=1) - p
        s[:, 0] += L
        collided |= (s < 0).any(axis=1)
    return bool(np.all(window <= tol * x0) and not collided.any())


def plain_search(ring, K, res=0.01, upper=10.0):
    lo, hi = 0, int(round(upper / res)) + 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if plain_simulate(ring, K, mid * res) else (lo, mid)
    return lo * res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the plain binary search")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    ring = traffic.RingRoad()
    K = ring.h2_controller()
    traffic.simulate(ring, K, 1.0, trajectories=2, horizon=1.0)  # compile (cached on disk afterwards)
    for hold in (1.59, 2.29):
        st0, t0 = timed(plain_simulate, ring, K, hold)
        sim, t1 = timed(traffic.simulate, ring, K, hold, record_every=None)
        sim_full, t2 = timed(traffic.simulate, ring, K, hold, record_every=None, settle=0.0, diverge=0.0)
        print(f"one 300 s simulation, hold {hold}: plain {t0:6.2f} s ({'stable' if st0 else 'unstable'}), "
              f"ours {t1:5.2f} s ({'stable' if sim.stable else 'unstable'}) -> {t0 / t1:5.1f}x; "
              f"ours without early stops {t2:5.2f} s -> {t0 / t2:5.1f}x")
    ours, t_ours = timed(traffic.simulation_hold_limit, ring, K, bracket="exact")
    plain_bis, t_pb = timed(traffic.simulation_hold_limit, ring, K)
    line = (f"simulation hold limit: ours (exact bracket) {ours.delta:.2f} s in {t_ours:5.2f} s "
            f"({len(ours.probes)} runs); ours on [0, 10] {plain_bis.delta:.2f} s in {t_pb:5.2f} s")
    if not args.quick:
        base, t_base = timed(plain_search, ring, K)
        line += f"; plain loop on [0, 10] {base:.2f} s in {t_base:6.2f} s -> {t_base / t_ours:5.1f}x"
        line += " (same)" if math.isclose(base, ours.delta) else " (DIFFERENT)"
    print(line)


if __name__ == "__main__":
    main()
