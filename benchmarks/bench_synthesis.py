"""Speed of the lifted synthesis on the OVM ring: the structured solver against Clarabel, in one process.

    python benchmarks/bench_synthesis.py [--quick]

* The guaranteed-cost synthesis SDP (unknown ``[Q; Y; Z_c]``, 10 holds on
  ``[0, delta]``, one bound block) of the 8-vehicle ring (15 states) at 3 s
  and of the paper's ring (39 states) at 5 s: :func:`sampledata.lmi.dense.maximise`
  against Clarabel through cvxpy (the plain baseline: the same blocks,
  ``solve_blocks(..., solver="CLARABEL")``, without the SCS fallback), with
  each answer's objective and the worst eigenvalue of its blocks (negative:
  the point violates them).
* The whole design (:func:`sampledata.lifted_state_feedback`, the synthesis,
  the lifted certificate and the verified bound) of the same rings: the issue's
  target is 60 s at 39 states.
* The lifted check of the designed gain with the Taylor model of the held flow
  against the curvature bounds alone (the check before issue 25).

``--quick`` skips Clarabel at 39 states: it runs up to its time limit of 900 s
and holds about 17 GB (of this machine's 24) while it does.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import sampledata as sd
import traffic
from sampledata.lmi import lifted, lifted_synthesis as ls, solve
from sampledata.lmi.dense import Stacked
from sampledata.scaling import normalise


def blocks_of(road: traffic.RingRoad, delta: float):
    """The synthesis SDP of :func:`sampledata.lifted_state_feedback` (objective "cost"), as it builds it."""
    plant = road.analysis_plant()
    Q, R = road.cost_weights()
    n, m = plant.nstates, plant.ninputs
    norm = normalise(sd.SampledDataSystem(plant, np.zeros((m, n))))
    d, c = norm.d, norm.c
    unknown = Stacked(((n, True), (m, False), (n, True)), n)
    goal = np.zeros((unknown.rows, n))
    goal[n + m:] = -np.eye(n)
    hs = np.linspace(0.0, norm.time(delta), 10)
    blocks = ls.synthesis_blocks(norm.system.A, norm.system.B, hs, unknown,
                                 weights=(Q * d[:, None] * d[None, :] / c, R / c), X0h=np.diag(1 / d))
    return unknown, blocks, goal


def worst(blocks, X) -> float:
    """The least eigenvalue over the blocks ``C - A(X)`` at a point (>= 0: the point satisfies them)."""
    out = np.inf
    for b in blocks:
        A = sum(c * (L.T @ X @ R) for L, R, c in b.terms)
        C = 0 if b.C is None else b.C
        out = min(out, float(np.linalg.eigvalsh(C - (A + A.T) / 2)[0]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="no Clarabel at 39 states")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    solve.FALLBACK.clear()  # Clarabel's own answer, not SCS's after it
    cases = [("OVM ring n=8 (15 states)", traffic.RingRoad(8, 160.0), 3.0), ("OVM ring n=20 (39 states)",
                                                                           traffic.RingRoad(), 5.0)]
    print(f"{'plant':26s} {'delta':>5s}  {'solver':24s} {'status':>22s} {'time':>9s} {'objective':>12s} "
          f"{'worst eig':>10s}")
    for name, road, delta in cases:
        unknown, blocks, goal = blocks_of(road, delta)
        rows = []
        for who, solver in (("dense.py maximise (ours)", solve.DENSE), ("Clarabel via cvxpy", "CLARABEL")):
            if args.quick and solver == "CLARABEL" and road.n == 20:
                print(f"{name:26s} {delta:5g}  {who:24s} {'skipped (--quick)':>22s}")
                continue
            t0 = time.perf_counter()
            limit = {"time_limit": 900.0} if solver == "CLARABEL" else {}
            failure, stats, X, _ = solve.solve_blocks(unknown, blocks, goal, solver=solver, **limit)
            wall = time.perf_counter() - t0
            obj = float(np.vdot(goal, X)) if X is not None else float("nan")
            rows.append(wall)
            print(f"{name:26s} {delta:5g}  {who:24s} {stats.raw_status:>22s} {wall:7.2f} s {-obj:12.6g} "
                  f"{worst(blocks, X) if X is not None else float('nan'):10.2e}")
        if len(rows) == 2:
            print(f"{'':26s} {'':5s}  ratio Clarabel / ours: {rows[1] / rows[0]:.1f}x")
    print()
    print(f"{'plant':26s} {'delta':>5s}  {'whole design':>14s} {'certified':>10s} {'guaranteed':>11s} "
          f"{'exact limit':>12s}")
    designs = {}
    for name, road, delta in cases:
        plant = road.analysis_plant()
        Q, R = road.cost_weights()
        t0 = time.perf_counter()
        res = sd.lifted_state_feedback(plant, delta, objective="cost", Q=Q, R=R)
        wall = time.perf_counter() - t0
        designs[name] = (sd.SampledDataSystem(plant, res.K), delta)
        print(f"{name:26s} {delta:5g}  {wall:12.1f} s {str(res.certified):>10s} {res.guaranteed_cost:11.5g} "
              f"{float(sd.periodic_hold_limit(designs[name][0])):12.4f}")
    print()
    print(f"{'plant':26s} {'delta':>5s}  {'curvature bounds alone':>32s} {'with the Taylor model (ours)':>32s}"
          f" {'ratio':>7s}")
    models = lifted._StaticFamily.models
    for name, (sys, delta) in designs.items():
        out = []
        for use in (False, True):
            lifted._StaticFamily.models = models if use else (lambda self, P: [])  # type: ignore[method-assign]
            t0 = time.perf_counter()
            cert = sd.lifted_certificate(sys, delta)
            out.append((cert.status.name, time.perf_counter() - t0))
        lifted._StaticFamily.models = models  # type: ignore[method-assign]
        (s0, t0_), (s1, t1) = out
        print(f"{name:26s} {delta:5g}  {s0:>20s} {t0_:9.2f} s {s1:>20s} {t1:9.2f} s {t0_ / t1:6.1f}x")


if __name__ == "__main__":
    main()
