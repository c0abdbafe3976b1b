"""Speed of the mixed-traffic certificates on the ring with several guided vehicles, in one process.

    python benchmarks/bench_mixed.py [--quick]

* The lifted certificate of the 20-vehicle ring with 4 and 20 guided
  vehicles (39 states, as many inputs) at 99 % of its exact limit, against
  the one-input ring's (the baseline: the cost of the inputs;
  ``bench_lifted.py`` measures the structured solver against Clarabel).
* The staggered certificate (one matrix per phase) of the evenly staggered
  ring at 95 % of the equal-gap limit, gaps in ``[delta / 2, delta]``: the
  ring's rotation proposing through the structured solver, against the
  per-phase SDP through cvxpy and SCS (the plain baseline).
* The common certificate of three populations of drivers (spread 10 %) at
  1.6 s, against the lifted certificate of one of them.

``--quick`` skips the SCS baseline of 20 phases.
"""

from __future__ import annotations

import argparse
import time
import warnings

import sampledata as sd
import traffic
from bench_core import timed
from traffic.drivers import random_drivers
from traffic.mixed_study import evenly_spaced


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="no SCS baseline of 20 phases")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"{'certificate':34s} {'guided':>6s} {'delta':>7s} {'baseline':>24s} {'ours':>24s} {'ratio':>7s}")
    one = traffic.RingRoad()
    base_sys = one.sampled_data(one.h2_controller())
    c0, t0 = timed(sd.lifted_certificate, base_sys, round(0.99 * float(sd.periodic_hold_limit(base_sys)), 3))
    for count in (4, 20):
        ring = traffic.RingRoad(guided=evenly_spaced(20, count))
        sys = ring.sampled_data(ring.h2_controller())
        delta = round(0.99 * float(sd.periodic_hold_limit(sys)), 3)
        c1, t1 = timed(sd.lifted_certificate, sys, delta)
        print(f"{'lifted (1 guided | these)':34s} {count:6d} {delta:7.3f} {c0.status.name:>14s} {t0:7.2f} s "
              f"{c1.status.name:>14s} {t1:7.2f} s {t1 / t0:6.1f}x")
    for count in (2, 4, 20):
        ring = traffic.RingRoad(guided=evenly_spaced(20, count))
        loop = sd.StaggeredLoop(ring.sampled_data(ring.h2_controller()))
        delta = round(0.95 * float(sd.periodic_hold_limit(loop)) / count, 4)
        kw = dict(shortest=delta / 2)
        c1, t1 = timed(sd.staggered_certificate, loop, delta, symmetry=ring.rotation(), **kw)
        if args.quick and count > 4:
            base, ratio = f"{'skipped':>24s}", ""
        else:
            c0, t0 = timed(sd.staggered_certificate, loop, delta, solver="SCS", **kw)
            base, ratio = f"{c0.status.name:>14s} {t0:7.2f} s", f"{t0 / t1:6.1f}x"
        print(f"{'staggered (SCS | rotation + DENSE)':34s} {count:6d} {delta:7.4f} {base} {c1.status.name:>14s} "
              f"{t1:7.2f} s {ratio}")
    K = traffic.RingRoad().h2_controller()
    systems = [traffic.RingRoad(ovm=random_drivers(20, 0.1, seed=s)).sampled_data(K) for s in range(3)]
    c0, t0 = timed(sd.lifted_certificate, systems[0], 1.6)
    c1, t1 = timed(sd.robust_certificate, systems, 1.6)
    print(f"{'robust, 3 populations (one | all)':34s} {1:6d} {1.6:7.3f} {c0.status.name:>14s} {t0:7.2f} s "
          f"{c1.status.name:>14s} {t1:7.2f} s {t1 / t0:6.1f}x")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"(total {time.perf_counter() - start:.0f} s)")
