"""The solver decision of issue 21: CVXOPT's conelp with our structured KKT solver against dense.py.

    pip install cvxopt                             # not a dependency of the package
    python benchmarks/bench_solver.py              # 15 and 39 states
    python benchmarks/bench_solver.py --large      # also 99 states (several minutes)

The problem is the lifted certificate's SDP (maximise t with
``t I <= P <= I`` and one n x n congruence block per hold of the grid) of the
OVM ring with the H2 gain, n = 8, 20 and 50 vehicles (15, 39 and 99 states),
captured from :func:`sampledata.lifted_certificate` at 95 % of the exact
periodic limit. Both solvers get the same blocks, and both form the same
Schur complement ``sum_j A_j^*(W_j A_j(.) W_j)`` from the symmetrised
Kronecker algebra (``_Stack.schur`` of :mod:`sampledata.lmi.dense`):

* ours: :func:`sampledata.lmi.dense.max_margin` (Mehrotra predictor-corrector,
  the Nesterov-Todd scaling);
* CVXOPT with our KKT: ``cvxopt.solvers.conelp`` with ``G`` as a function and
  a ``kktsolver`` that builds the same Schur complement with cvxopt's scaling
  (``(W^T W)^-1 u = S u S``, ``S = rti rti^T``) and solves it by Cholesky,
  with four steps of cvxopt's iterative refinement (with none or one it
  stalls or fails: the normal equations lose accuracy near the optimum);
  cvxopt's own path following and its default tolerances;
* CVXOPT alone: conelp with its own QR-based KKT solver, which needs ``G`` as
  a dense matrix (k n^2 x n(n+1)/2: 2.4 GB at 99 states, not run).

* Clarabel through cvxpy (:func:`sampledata.lmi.solve.solve_congruences`): it
  stops inaccurate at 15 and 39 states, and SCS, the fallback, solves; the
  iterations are SCS's. Not run at 99 states (hours).

SDPA, about 40 s for one 39-state solve, was measured before dense.py was
written (issue 11); it is not on the package registries this project uses.
The table gives each solve's time, its iterations and the verified margin of
its P (the lifted interval check on the whole hold interval), and the ratio
CVXOPT / ours. The issue's rule: within 1.5 times, use the library.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import sampledata as sd
import traffic
from sampledata.lmi import _interval, dense, lifted, solve
from sampledata._symmetric import Svec
from sampledata.lmi._interval import Verifier
from sampledata.scaling import normalise

SHOW = False


def captured_blocks(sys: sd.SampledDataSystem, delta: float) -> tuple[list, int]:
    """The congruence blocks and the size of the lifted certificate's first SDP."""
    got: list = []
    real = _interval.solve_congruences

    def capture(blocks, n, solver):
        got.append((list(blocks), n))
        return real(blocks, n, solver)

    _interval.solve_congruences = capture
    try:
        sd.lifted_certificate(sys, delta, rounds=1, budget=2)
    finally:
        _interval.solve_congruences = real
    return got[0]


def as_congruences(blocks: list, n: int) -> list[dense.Congruence]:
    """The LMIs as :func:`sampledata.lmi.solve.solve_congruences` hands them to dense.py."""
    I = np.eye(n)
    return ([dense.Congruence(((I, I, -1.0),), tau=1.0), dense.Congruence(((I, I, 1.0),), C=I)]
            + [dense.Congruence(tuple(terms), tau=1.0) for terms in blocks])


def cvxopt_margin(blocks: list[dense.Congruence], structured: bool = True, refinement: int = 4):
    """``max t`` s.t. every block ``C_j - A_j(P) - tau_j t I >= 0`` by cvxopt's conelp with a structured KKT."""
    import cvxopt
    from cvxopt import matrix, solvers

    st = dense._Stack(blocks)
    n, k = st.n, st.k
    sv = Svec(n)
    m = sv.m

    def block_vectors(Z):  # (k, n, n) -> cvxopt 's' vector, column-major
        return matrix(np.concatenate([Zj.T.ravel() for Zj in Z]))

    def block_matrices(v):  # cvxopt 's' vector -> (k, n, n), symmetric from the lower triangle
        Z = np.array(v).reshape(k, n, n).transpose(0, 2, 1)
        low = np.tril(Z)
        return low + np.tril(Z, -1).transpose(0, 2, 1)

    def G(x, y, alpha=1.0, beta=0.0, trans="N"):  # y := alpha G x + beta y, or with G^T
        if trans == "N":
            xv = np.array(x).ravel()
            out = block_vectors(st.apply(sv.mat(xv[:m]), xv[m]))
        else:
            P_part, t_part = st.adjoint(block_matrices(x))
            out = matrix(np.append(sv.vec(P_part), t_part))
        y[:] = alpha * out + beta * y

    def kktsolver(W):
        rti = [np.array(r) for r in W["rti"]]
        r = [np.array(r) for r in W["r"]]
        S = np.array([R @ R.T for R in rti])  # (W^T W)^-1 (u) = S u S
        H = st.schur(sv, S)
        H[np.diag_indices_from(H)] += 1e-14 * np.trace(H) / (m + 1)
        factor = np.linalg.cholesky(H)

        def f(x, y, z):
            bz = block_matrices(z)
            P_part, t_part = st.adjoint(S @ bz @ S)
            rhs = np.array(x).ravel() + np.append(sv.vec(P_part), t_part)
            ux = np.linalg.solve(factor.T, np.linalg.solve(factor, rhs))
            Gu = st.apply(sv.mat(ux[:m]), ux[m])
            uz = S @ (Gu - bz) @ S
            x[:] = matrix(ux)
            z[:] = block_vectors(np.array([R.T @ U @ R for R, U in zip(r, uz)]))
        return f

    c = matrix(np.append(np.zeros(m), -1.0))
    dims = {"l": 0, "q": [], "s": [n] * k}
    # the normal equations lose accuracy near the optimum: without refinement steps cvxopt stalls (status
    # "unknown" after 100 iterations at 39 states) or its scaling update fails (15 states)
    solvers.options.update({"show_progress": SHOW, "refinement": refinement if structured else 1})
    if structured:
        G_used, h, kkt = G, block_vectors(st.C), kktsolver
    else:  # cvxopt's own QR-based KKT needs G as a dense matrix (lower triangles of the blocks)
        cols = []
        for i in range(m + 1):
            e = np.zeros(m + 1)
            e[i] = 1.0
            cols.append(np.concatenate([np.tril(Z).T.ravel() for Z in st.apply(sv.mat(e[:m]), e[m])]))
        G_used, h, kkt = matrix(np.array(cols).T), matrix(np.concatenate([np.tril(Z).T.ravel() for Z in st.C])), None
    start = time.perf_counter()
    try:
        sol = solvers.conelp(c, G_used, h, dims, kktsolver=kkt) if kkt else solvers.conelp(c, G_used, h, dims)
    except (ArithmeticError, ValueError) as err:  # cvxopt's scaling update fails when its directions are inaccurate
        return f"crashed ({type(err).__name__})", None, np.nan, -1, time.perf_counter() - start, cvxopt.__version__
    elapsed = time.perf_counter() - start
    x = np.array(sol["x"]).ravel()
    return sol["status"], sv.mat(x[:m]), float(x[m]), int(sol["iterations"]), elapsed, cvxopt.__version__


def verified_margin(sys, delta, P) -> float:
    norm = normalise(sys)
    v = Verifier(lifted._StaticFamily.of(norm.system).cached(), (P + P.T) / 2, 4000)
    return v.run(0.0, norm.time(delta), 1e-9)[0]


def clarabel(blocks: list, n: int):
    start = time.perf_counter()
    failure, stats, t, P = solve.solve_congruences(blocks, n, "CLARABEL")
    status = "optimal" if failure is None else failure.name.lower()
    return status, stats.num_iters if stats.num_iters is not None else -1, time.perf_counter() - start, P


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--large", action="store_true", help="also the 99-state ring (several minutes)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    sizes = (8, 20, 50) if args.large else (8, 20)
    print(f"{'plant':26s} {'blocks':>6s}  solver                              status  iterations     time   "
          f"verified margin of its P   ratio to ours")
    version = "?"
    for vehicles in sizes:
        ring = traffic.RingRoad(n=vehicles, length=20.0 * vehicles)
        sys = ring.sampled_data(ring.h2_controller())
        delta = 0.95 * sd.periodic_hold_limit(sys)
        terms, n = captured_blocks(sys, delta)
        blocks = as_congruences(terms, n)
        name = f"OVM ring n={vehicles} ({sys.nstates} states)"
        ours = dense.max_margin(blocks)
        rows = [("dense.py (ours)", ours.status, ours.iterations, ours.wall_time, ours.P)]
        for label, structured in [("CVXOPT conelp + structured KKT", True)] + (
                [("CVXOPT conelp, its own KKT", False)] if vehicles < 50 else []):  # 99 states: a 2.4 GB G
            status, P, _, iters, elapsed, version = cvxopt_margin(blocks, structured)
            rows.append((label, status, iters, elapsed, P))
        if vehicles < 50:  # about 100 s at 39 states; hours at 99
            rows.append(("Clarabel via cvxpy (SCS after it)", *clarabel(terms, n)))
        for label, status, iters, elapsed, P in rows:
            got = verified_margin(sys, delta, P) if P is not None else float("nan")
            print(f"{name:26s} {len(blocks):6d}  {label:34s} {status:>10s} {iters:6d} {elapsed:10.2f} s "
                  f"{got:12.3e} {elapsed / ours.wall_time:14.1f}x", flush=True)
    print(f"(cvxopt {version}; a margin of -inf: the P fails the interval check)")


if __name__ == "__main__":
    main()
