"""Speed of the safety certificates on the OVM ring, each against a plain baseline in the same process.

    python benchmarks/bench_safety.py [--quick]

* The safe-set SDP of :func:`sampledata.largest_safe_set` (the paper's
  perturbation shape, brake rows, 10 holds, one round) on the 8-vehicle ring
  (15 states) and the paper's (39 states) at 1 s: the structured solver
  against Clarabel through cvxpy (``solver="CLARABEL"``), each proposal
  certified the same way afterwards; with the level each gives.
* The disturbance's proofs (decay and push of the remainder's 19 columns) on
  top of the safe level of the same certificate: ``safe_level(...,
  disturbance=)`` against ``safe_level(...)``.
* 10,000 nonlinear runs from the boundary of the certified set
  (:func:`traffic.safety_study.boundary_validation`, holds chosen to push
  towards a face) against the same runs with the periodic hold.

``--quick`` skips Clarabel at 39 states.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import sampledata as sd
import traffic
from traffic.safety import perturbation_map, remainder_columns, safe_polytope
from traffic.safety_study import boundary_validation
from traffic.simulate import PAPER_PERTURBATION, simulate


def problem(road: traffic.RingRoad):
    K = road.h2_controller()
    sys = road.sampled_data(K)
    H, b = safe_polytope(road, brake=True)
    M = perturbation_map(road)
    a = np.tile(np.asarray(PAPER_PERTURBATION, dtype=float), road.n)
    return K, sys, H, b, M @ np.diag(a * a) @ M.T


def timed(f):
    start = time.perf_counter()
    out = f()
    return out, time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip Clarabel at 39 states")
    args = ap.parse_args()
    for road in (traffic.RingRoad(8, 160.0), traffic.RingRoad()):
        K, sys, H, b, W = problem(road)
        n = sys.nstates
        print(f"ring n={road.n} ({n} states), hold 1 s")
        solvers = ["DENSE"] if args.quick and n > 20 else ["DENSE", "CLARABEL"]
        base = None
        for solver in solvers:
            safe, t = timed(lambda: sd.largest_safe_set(sys, H, b, 1.0, shape=W, solver=solver, rounds=1))
            base = base or t
            print(f"  largest_safe_set {solver:8s}: {t:8.2f} s ({t / base:5.1f}x)  level {safe.level:.6g}  "
                  f"{safe.stats.summary() if safe.stats else 'no SDP'}")
        cert = sd.largest_safe_set(sys, H, b, 1.0, shape=W, rounds=1).certificate
        plain, t0 = timed(lambda: sd.safe_level(sys, H, b, 1.0, certificate=cert))
        Bw, _ = remainder_columns(road)
        pushed, t1 = timed(lambda: sd.safe_level(sys, H, b, 1.0, certificate=cert, disturbance=Bw))
        print(f"  safe_level {t0:.2f} s; with the remainder's {Bw.shape[1]} columns {t1:.2f} s "
              f"({t1 / t0:.1f}x): decay {pushed.decay:.4g} /s, w_max {pushed.w_max:.3g}")
    road = traffic.RingRoad()
    K, sys, H, b, W = problem(road)
    safe = sd.largest_safe_set(sys, H, b, 1.0, shape=W)
    check, t = timed(lambda: boundary_validation(road, safe, K, runs=10_000, horizon=60.0))
    back = np.linalg.pinv(perturbation_map(road))
    rng = np.random.default_rng(0)
    u = rng.normal(size=(10_000, sys.nstates))
    L = np.linalg.cholesky(np.linalg.inv(safe.P))
    z = np.sqrt(safe.level) * (u / np.linalg.norm(u, axis=1, keepdims=True)) @ L.T
    _, tp = timed(lambda: [simulate(road, K, 1.0, trajectories=1000, horizon=60.0, start=z[i:i + 1000] @ back.T,
                                    record_every=0.1, settle=0.0, diverge=0.0) for i in range(0, 10_000, 1000)])
    print(f"10,000 boundary runs, 60 s each: adversarial holds {t:.1f} s, periodic hold {tp:.1f} s "
          f"({t / tp:.1f}x); {check.collisions} collisions, {check.braked} braked, barrier {check.barrier:.6f}")


if __name__ == "__main__":
    main()
