"""Speed of the mean-square radius and the expected cost against a plain baseline, in one process.

    python benchmarks/bench_timing.py

Baseline: the spectral radius of the full Kronecker matrix ``sum_i w_i Phi_i (x) Phi_i``
(``n^2 x n^2``, every Phi from its own matrix exponential, numpy's ``eigvals``).
Ours: :func:`sampledata.mean_square_radius` (the map on symmetric matrices,
``n (n + 1) / 2`` coordinates, assembled by the symmetrised Kronecker algebra of
:mod:`sampledata.lmi.dense`) and :func:`sampledata.expected_cost`. Issue 23
asks for at most 2 s each on the 39-state ring.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.stats

import sampledata as sd
from bench_core import plants, timed


def plain_radius(loop, holds) -> float:
    h, w = sd.hold_distribution(holds)
    M = sum(p * np.kron(loop.lifted_matrix(float(x)), loop.lifted_matrix(float(x))) for x, p in zip(h, w))
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def main() -> None:
    warnings.simplefilter("ignore")
    print(f"{'plant':28s} {'holds':24s} {'nodes':>5s} {'plain radius':>22s} {'ours':>18s} {'ratio':>7s} "
          f"{'expected cost':>22s}")
    for name, sys, _ in plants():
        exact = float(sd.periodic_hold_limit(sys))
        for label, dist in ((f"uniform [0, {exact:.2f}]", scipy.stats.uniform(0, exact)),
                            (f"exponential, mean {exact / 3:.2f}", scipy.stats.expon(scale=exact / 3))):
            nodes = sd.hold_distribution(dist)[0].size
            r0, t0 = timed(plain_radius, sys, dist)
            r1, t1 = timed(sd.mean_square_radius, sys, dist)
            Q, R = np.eye(sys.nstates), np.eye(sys.B.shape[1])
            c, tc = timed(sd.expected_cost, sys, dist, Q, R)
            assert abs(r0 - r1) <= 1e-8 * max(1.0, r0)
            print(f"{name:28s} {label:24s} {nodes:5d} {r0:10.6f} {t0:9.2f} s {r1:8.6f} {t1:7.2f} s "
                  f"{t0 / t1:6.1f}x {c:12.4g} {tc:7.2f} s")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"(total {time.perf_counter() - start:.0f} s)")
