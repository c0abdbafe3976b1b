"""Issue 43's calls, idle and beside one busy process, against plain numpy/scipy code in the same run.

    python benchmarks/bench_fast.py            # every call, idle then beside a busy process
    python benchmarks/bench_fast.py --quick    # without the two slowest (the 99-state ring, the 3-state uniform)

The busy process is a Python loop spinning on one core (another notebook, a
Dask worker, a test worker). Each line: the call's time idle and busy, their
ratio (issue 43 asks at most 2), and the plain code's time where there is
one (own Kronecker closed forms, point quadratures and renormalised products,
each map from its own ``scipy.linalg.expm``; run on the BLAS threads numpy
starts with, as a user's code would be).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import subprocess
import sys
import time
import warnings

import control
import numpy as np
import scipy.linalg
import scipy.stats as st

import sampledata as sd
import traffic
from bench_core import timed
from traffic.cli import main as traffic_main
from traffic.presets import preset


def plain_exponential_radius(loop, theta: float) -> float:
    """``rho(E[Phi (x) Phi])`` for exponential holds in closed form: one dense solve of size ``(2n)^2``."""
    A, A1 = np.asarray(loop.A), np.asarray(loop.A1)
    n = A.shape[0]
    M = np.block([[A, A1], [np.zeros((n, 2 * n))]])
    C, R, I = np.eye(n, 2 * n), np.vstack([np.eye(n), np.eye(n)]), np.eye(2 * n)
    S = np.kron(M, I) + np.kron(I, M)
    mean = np.kron(C, C) @ np.linalg.solve(np.eye(S.shape[0]) - theta * S, np.kron(R, R))
    return float(np.max(np.abs(np.linalg.eigvals(mean))))


def plain_quadrature_radius(loop, dist, nodes: int = 400) -> float:
    """A point quadrature (equal-probability nodes) of ``E[Phi (x) Phi]``; no error bound, tail cut off."""
    h = dist.ppf((np.arange(nodes) + 0.5) / nodes)
    Phis = [plain_map(loop, float(x)) for x in h]
    return float(np.max(np.abs(np.linalg.eigvals(sum(np.kron(P, P) for P in Phis) / nodes))))


def plain_map(loop, h: float) -> np.ndarray:
    A, A1 = np.asarray(loop.A), np.asarray(loop.A1)
    n = A.shape[0]
    E = scipy.linalg.expm(h * np.block([[A, A1], [np.zeros((n, 2 * n))]]))
    return E[:n, :n] + E[:n, n:]


def plain_exponent(loop, dist, samples: int, seed: int = 0) -> float:
    holds = dist.rvs(size=samples, random_state=np.random.default_rng(seed))
    z, total = np.ones(loop.nstates) / math.sqrt(loop.nstates), 0.0
    for h in holds:
        z = plain_map(loop, float(h)) @ z
        nz = float(np.linalg.norm(z))
        total += math.log(nz)
        z /= nz
    return total / samples


def plain_crossing(loop, family, upper: float, samples: int = 20_000, steps: int = 10) -> float:
    """Where a plain Monte Carlo exponent crosses 0, by bisection on ``(0, upper]`` (common random numbers)."""
    lo, hi = 0.0, upper
    for _ in range(steps):
        mid = (lo + hi) / 2
        if plain_exponent(loop, family.at(mid).distribution, samples) < 0:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def cli(*argv: str) -> None:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert traffic_main(list(argv)) == 0


def cases(quick: bool):
    scalar = sd.SampledDataSystem(control.ss([[1.0]], [[1.0]], [[1.0]], 0), [[1.02]])
    classic = sd.SampledDataSystem(control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0), [[3.75, 11.5]])
    sugiyama = preset("sugiyama").road()
    ring43 = sugiyama.sampled_data(sugiyama.h2_controller())
    small = traffic.RingRoad(n=3, length=60.0)
    ring5 = small.sampled_data(small.h2_controller())
    A = np.array([[0, 1, 0], [0, 0, 1], [-1, -2, -1.5]])
    B = np.array([[0], [0], [1.0]])
    lqr = sd.SampledDataSystem(control.ss(A, B, np.eye(3), 0), control.lqr(A, B, np.eye(3), np.eye(1))[0])
    ex = float(sd.periodic_hold_limit(classic))
    expo = st.expon(scale=ex / 3)
    yield ("mean_square_radius, scalar, exponential", lambda: sd.mean_square_radius(
        scalar, sd.Holds.random(st.expon(scale=0.3))), lambda: plain_exponential_radius(scalar, 0.3))
    yield ("mean_square_radius, scalar, log-normal", lambda: sd.mean_square_radius(
        scalar, sd.Holds.random(st.lognorm(0.5, scale=0.3))),
        lambda: plain_quadrature_radius(scalar, st.lognorm(0.5, scale=0.3)))
    yield ("mean_square_radius, classic, uniform", lambda: sd.mean_square_radius(
        classic, sd.Holds.random(st.uniform(0, ex))), lambda: plain_quadrature_radius(classic, st.uniform(0, ex)))
    yield ("mean_square_radius, classic, exponential", lambda: sd.mean_square_radius(
        classic, sd.Holds.random(expo)), lambda: plain_exponential_radius(classic, ex / 3))
    ex43 = float(sd.periodic_hold_limit(ring43))
    yield ("mean_square_radius, Sugiyama (43), exponential", lambda: sd.mean_square_radius(
        ring43, sd.Holds.random(st.expon(scale=ex43 / 3))), lambda: plain_exponential_radius(ring43, ex43 / 3))
    yield ("mean_square_radius, Sugiyama (43), uniform", lambda: sd.mean_square_radius(
        ring43, sd.Holds.random(st.uniform(0, ex43))), None)
    yield ("lyapunov_exponent, classic, exponential", lambda: sd.lyapunov_exponent(
        classic, sd.Holds.random(expo)), lambda: plain_exponent(classic, expo, 10_000))
    fam = sd.HoldFamily.exponential()
    yield ("almost_sure_hold_limit, classic, exponential", lambda: sd.almost_sure_hold_limit(classic, fam),
           lambda: plain_crossing(classic, fam, 4 * ex))
    yield ("almost_sure_hold_limit, classic, uniform", lambda: sd.almost_sure_hold_limit(classic, "uniform"),
           lambda: plain_crossing(classic, sd.HoldFamily.uniform(), 4 * ex))
    yield ("almost_sure_hold_limit, 5-state ring, exponential", lambda: sd.almost_sure_hold_limit(ring5, fam), None)
    yield ("mean_square_hold_limit, 3-state LQR, exponential", lambda: sd.mean_square_hold_limit(lqr, fam), None)
    if not quick:
        yield ("mean_square_hold_limit, 3-state LQR, uniform", lambda: sd.mean_square_hold_limit(lqr, "uniform"),
               None)
    yield ("lifted_hold_limit, Sugiyama (43 states)", lambda: sd.lifted_hold_limit(ring43, 0.01, upper=ex43), None)
    yield ("traffic hold-limit --preset sugiyama --no-simulation",
           lambda: cli("hold-limit", "--preset", "sugiyama", "--no-simulation"), None)
    yield ("traffic safety --hold 1", lambda: cli("safety", "--hold", "1"), None)
    if not quick:
        yield ("traffic hold-limit --n 50 --length 1000 --no-simulation",
               lambda: cli("hold-limit", "--n", "50", "--length", "1000", "--no-simulation"), None)


def run(quick: bool, busy: bool) -> dict[str, tuple[float, str, float | None, str]]:
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
    out = {}
    try:
        time.sleep(0.5 if busy else 0.0)
        for name, ours, plain in cases(quick):
            got, t = timed(ours)
            ref, tp = timed(plain) if plain is not None else (None, None)
            out[name] = (t, f"{float(got):.6g}" if isinstance(got, float) else "", tp,
                         f"{ref:.6g}" if isinstance(ref, float) else "")
            print(f"  {'busy' if busy else 'idle'} {name}: {t:.2f} s", file=sys.stderr, flush=True)
    finally:
        if spinner is not None:
            spinner.kill()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the two slowest calls")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    cli("hold-limit", "--n", "4", "--length", "80", "--no-lifted")  # compile and import first
    idle = run(args.quick, busy=False)
    busy = run(args.quick, busy=True)
    print(f"{'call':56s} {'ours idle':>10s} {'busy':>9s} {'ratio':>6s}  {'answer':>12s}   {'plain idle':>10s} "
          f"{'plain answer':>12s}")
    for name, (t, got, tp, ref) in idle.items():
        tb = busy[name][0]
        plain = f"{tp:8.3f} s {ref:>12s}" if tp is not None else f"{'-':>10s} {'':12s}"
        print(f"{name:56s} {t:8.3f} s {tb:7.3f} s {tb / t:5.2f}x  {got:>12s}   {plain}")


if __name__ == "__main__":
    main()
