"""The lifted certificate of a large ring: the 199-state OVM ring (n = 100), one certificate near its limit.

    python benchmarks/bench_large.py          # about 15 minutes on 2 cores
    python benchmarks/bench_large.py --n 50   # the 99-state ring, under a minute

The certificate is asked at one grid step (0.01 s) below the exact periodic
limit rounded down; its time, the solver's status (``early``: the SDP
stopped at half its margin's upper bound) and its iterations are printed.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import sampledata as sd
import traffic


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="vehicles (20 m apart)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    ring = traffic.RingRoad(n=args.n, length=20.0 * args.n)
    loop = ring.sampled_data(ring.h2_controller())
    exact = float(sd.periodic_hold_limit(loop))
    t1 = time.perf_counter()
    print(f"{loop.nstates} states, exact periodic limit {exact:.4f} s ({t1 - t0:.1f} s)", flush=True)
    delta = math.floor(exact * 100) / 100 - 0.01
    cert = sd.lifted_certificate(loop, delta)
    stats = cert.stats
    print(f"lifted certificate at {delta:.2f} s: {cert.status.name}, margin {cert.margin:.3g}, solver "
          f"{stats.raw_status if stats else '-'} {stats.num_iters if stats else 0} iterations, "
          f"{time.perf_counter() - t1:.1f} s")


if __name__ == "__main__":
    main()
