"""Speed of the random-timing answers against plain baselines, in one process.

    python benchmarks/bench_timing.py

Mean-square radius. Baseline: the spectral radius of the full Kronecker matrix
``E[Phi (x) Phi]`` (``n^2 x n^2``): for uniform holds on the point quadrature
of :func:`sampledata.hold_distribution` (every Phi from its own matrix
exponential), for exponential holds in closed form,
``(C (x) C) (I - theta (M (+) M))^-1 (R (x) R)`` with ``M`` the generator of
``(x, x_k)`` (one dense solve of size ``(2n)^2``: exact, no tail left out).
Ours: :func:`sampledata.mean_square_radius` (the map on symmetric matrices,
a proved enclosure) and :func:`sampledata.expected_cost` (enclosed too).
Issue 34 asks for at most 2 s each on the 39-state ring.

Lyapunov exponent. Baseline: a renormalised product of the same number of
maps, each from its own matrix exponential in a Python loop. Ours:
:func:`sampledata.lyapunov_exponent` (batched exponentials, and the certified
bound on top).
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.stats

import sampledata as sd
from bench_core import plants, timed


def plain_radius(loop, dist) -> float:
    if dist.dist.name == "expon":
        A, A1 = np.asarray(loop.A), np.asarray(loop.A1)
        n = A.shape[0]
        M = np.block([[A, A1], [np.zeros((n, 2 * n))]])
        C, R, I = np.eye(n, 2 * n), np.vstack([np.eye(n), np.eye(n)]), np.eye(2 * n)
        S = np.kron(M, I) + np.kron(I, M)
        mean = np.kron(C, C) @ np.linalg.solve(np.eye(S.shape[0]) - dist.mean() * S, np.kron(R, R))
        return float(np.max(np.abs(np.linalg.eigvals(mean))))
    h, w = sd.hold_distribution(dist)
    M = sum(p * np.kron(loop.lifted_matrix(float(x)), loop.lifted_matrix(float(x))) for x, p in zip(h, w))
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def plain_exponent(loop, dist, samples: int) -> float:
    holds = dist.rvs(size=samples, random_state=np.random.default_rng(0))
    z, total = np.ones(loop.nstates) / np.sqrt(loop.nstates), 0.0
    for h in holds:
        z = loop.lifted_matrix(float(h)) @ z
        nz = float(np.linalg.norm(z))
        total += np.log(nz)
        z /= nz
    return total / samples


def main() -> None:
    warnings.simplefilter("ignore")
    print(f"{'plant':28s} {'holds':24s} {'plain radius':>20s} {'ours (enclosure width)':>32s} {'ratio':>6s} "
          f"{'expected cost (width)':>28s}")
    for name, sys, _ in plants():
        exact = float(sd.periodic_hold_limit(sys))
        for label, dist in ((f"uniform [0, {exact:.2f}]", scipy.stats.uniform(0, exact)),
                            (f"exponential, mean {exact / 3:.2f}", scipy.stats.expon(scale=exact / 3))):
            r0, t0 = timed(plain_radius, sys, dist)
            r1, t1 = timed(sd.mean_square_radius, sys, sd.Holds.random(dist))
            Q, R = np.eye(sys.nstates), np.eye(sys.B.shape[1])
            c, tc = timed(sd.expected_cost, sys, sd.Holds.random(dist), Q, R)
            assert abs(r0 - r1) <= 1e-8 * max(1.0, r0) and r1.lower <= r0 * (1 + 1e-9)
            print(f"{name:28s} {label:24s} {r0:10.6f} {t0:7.2f} s {r1:9.6f} ({r1.width:8.1e}) {t1:6.2f} s "
                  f"{t0 / t1:5.1f}x {c:10.5g} ({c.upper - c.lower:7.1e}) {tc:5.2f} s")
    print()
    print(f"{'plant':28s} {'holds':24s} {'plain product':>22s} {'lyapunov_exponent':>22s} {'ratio':>6s} "
          f"{'certified bound':>16s}")
    samples = 10_000
    for name, sys, _ in plants():
        dist = scipy.stats.expon(scale=float(sd.periodic_hold_limit(sys)) / 3)
        e0, t0 = timed(plain_exponent, sys, dist, samples)
        e1, t1 = timed(sd.lyapunov_exponent, sys, sd.Holds.random(dist), samples=samples)
        print(f"{name:28s} {'exponential, mean %.2f' % dist.mean():24s} {e0:10.4f} {t0:8.2f} s "
              f"{e1.estimate:10.4f} {t1:8.2f} s {t0 / t1:5.1f}x {e1.upper:16.4f}")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"(total {time.perf_counter() - start:.0f} s)")
