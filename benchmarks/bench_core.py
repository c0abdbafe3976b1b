"""Speed of the sampledata core against plain baselines, in one process.

    python benchmarks/bench_core.py            # everything (the 39-state naive LK run takes tens of minutes)
    python benchmarks/bench_core.py --quick    # skips the naive LK run on the 39-state ring

Baselines:
* naive LK: the paper's LMIs as written (full U, 3n x 3n), a fresh cvxpy
  problem per delta, Clarabel, bisection of the 0.01 grid on [0, 10];
* naive exact: a fresh matrix exponential per 0.01 step up to the first
  unstable hold, then bisection with fresh exponentials;
* naive delay LK (reaction delay 0.2 s): the sawtooth LMIs at full size (no
  rank reduction), a fresh problem per delta, Clarabel, bisection below the
  exact delayed limit (ours adds the interval-delay form above the sawtooth one).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import control
import numpy as np

import sampledata as sd
import traffic
from sampledata.lmi.krasovskii import paper_lmi_feasible

RES = 0.01


def naive_lk(sys, upper=10.0):
    lo, hi = 0, int(round(upper / RES)) + 1
    solves = 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        solves += 1
        if paper_lmi_feasible(sys, mid * RES).certified:
            lo = mid
        else:
            hi = mid
    return lo * RES, solves


def naive_delay_lk(sys, sigma, upper):
    import cvxpy as cp

    from sampledata.lmi.delay import sawtooth_lmis

    n = sys.nstates
    lo, hi = 0, int(math.floor(upper / RES)) + 1
    solves = 0
    while hi - lo > 1:
        mid = (lo + hi) // 2
        solves += 1
        P, U, R = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        P2, P3 = cp.Variable((n, n)), cp.Variable((n, n))
        N0, N1 = sawtooth_lmis(sys.A, sys.A1, mid * RES, sigma, P, U, R, P2, P3)
        eps = 1e-6
        cons = [(N + N.T) / 2 << -eps * np.eye(N.shape[0]) for N in (N0, N1)]
        cons += [M >> eps * np.eye(n) for M in (P, U, R)]
        problem = cp.Problem(cp.Minimize(0), cons)
        try:
            problem.solve(solver="CLARABEL")
            ok = problem.status == "optimal"
        except cp.SolverError:
            ok = False
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo * RES, solves


def naive_exact(sys, h_max=100.0):
    rho = lambda h: max(abs(np.linalg.eigvals(sys.lifted_matrix(h))))  # noqa: E731
    h = RES
    while h <= h_max and rho(h) < 1:
        h += RES
    lo, hi = h - RES, h
    while hi - lo > 1e-6:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if rho(mid) < 1 else (lo, mid)
    return (lo + hi) / 2


def timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def plants():
    classic = sd.SampledDataSystem(control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0), [[3.75, 11.5]])
    yield "classic (2 states)", classic, True
    for n, length in ((8, 160.0), (20, 400.0)):
        ring = traffic.RingRoad(n=n, length=length)
        yield f"OVM ring n={n} ({2 * n - 1} states)", ring.sampled_data(ring.h2_controller()), n < 20


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the slowest naive runs")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"{'plant':28s} {'what':12s} {'naive':>18s} {'ours':>18s} {'ratio':>8s}")
    for name, sys, cheap in plants():
        (ex, t_ex) = timed(sd.periodic_hold_limit, sys)
        (ex0, t_ex0) = timed(naive_exact, sys)
        print(f"{name:28s} {'exact':12s} {ex0:8.5f} {t_ex0:7.3f} s {ex:8.5f} {t_ex:7.3f} s {t_ex0 / t_ex:7.1f}x")
        res, t_lk = timed(sd.lk_hold_limit, sys)
        nsolves = sum(p.kind in ("solve", "supremum") for p in res.probes)
        if cheap or not args.quick:
            (lk0, solves0), t_lk0 = timed(naive_lk, sys)
            naive = f"{lk0:5.2f} {t_lk0:9.2f} s"
            ratio = f"{t_lk0 / t_lk:7.1f}x"
            same = "same" if math.isclose(lk0, res.delta) else "DIFFERENT"
        else:
            naive, ratio, same, solves0 = f"{'skipped':>18s}", "    -", "", "-"
        print(f"{name:28s} {'LK':12s} {naive} {res.delta:5.2f} {t_lk:9.2f} s {ratio}  "
              f"{same} (solves: naive {solves0}, ours {nsolves}; margin {res.certificate.margin:.1e})")
        sigma = 0.2
        upper = sd.periodic_hold_limit(sys, reaction_delay=sigma)
        res, t_lk = timed(sd.lk_hold_limit, sys, reaction_delay=sigma, upper=upper)
        nsolves = sum(p.kind == "solve" for p in res.probes)
        form = "sawtooth" if "U" in res.certificate.matrices else "interval"
        if cheap or not args.quick:
            (lk0, solves0), t_lk0 = timed(naive_delay_lk, sys, sigma, upper)
            naive, ratio = f"{lk0:5.2f} {t_lk0:9.2f} s", f"{t_lk0 / t_lk:7.1f}x"
        else:
            naive, ratio, solves0 = f"{'skipped':>18s}", "    -", "-"
        print(f"{name:28s} {'LK Sigma=0.2':12s} {naive} {res.delta:5.2f} {t_lk:9.2f} s {ratio}  "
              f"({form} form; solves: naive {solves0}, ours {nsolves}; exact delayed limit {upper:.3f})")


if __name__ == "__main__":
    main()
