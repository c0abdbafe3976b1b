"""The lifted interval check with its curvature bounds against the norm bound alone, in one process.

    python benchmarks/bench_verifier.py

Baseline: the Taylor remainder of ``F(h)`` bounded from ``||A||`` and the
log-norm of ``A`` only (the bound before issue 21). Ours: that bound first,
then the modal bound and the same in the coordinates ``P^(1/2) x`` (the
P-relative bound), each tried only where the ones before do not prove an
interval. Both check the same SDP's ``P`` at the same hold; the table gives
the check's status, its interval splits and its time. The stiff family is a
fast stable state read by nothing (rate ``fast``) beside the classic loop;
the random loops are LQR-stabilised 4-state plants at 90 % of their exact
periodic limit. The searches at the end are :func:`sampledata.lifted_hold_limit`
with each bound.
"""

from __future__ import annotations

import time
import warnings

import control
import numpy as np

import sampledata as sd
from bench_core import plants
from sampledata.lmi import _interval, lifted
from sampledata.scaling import normalise


def stiff(fast: float) -> sd.SampledDataSystem:
    plant = control.ss([[0, 1, 0], [0, -0.1, 0], [1, 0, -fast]], [[0], [0.1], [0]], np.eye(3), 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5, 0.0]])


def random_loops(count: int):
    rng = np.random.default_rng(0)
    for i in range(count):
        A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 1))
        K = control.lqr(A, B, np.eye(4), 1)[0]
        yield f"random 4-state #{i}", sd.SampledDataSystem(control.ss(A, B, np.eye(4), 0), K)


class NormOnly(_interval.Verifier):
    """The baseline: only the first (norm) curvature bound."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.curvatures = self.curvatures[:1]


def check(sys: sd.SampledDataSystem, delta: float, verifier) -> tuple[str, int, float]:
    norm = normalise(sys)
    family = lifted._StaticFamily.of(norm.system).cached()
    proposal = sd.lifted_certificate(sys, delta, budget=2, rounds=1)  # the SDP's P, whatever its check says
    P = norm.normalised_matrices(proposal)["P"] if proposal.matrices else None
    if P is None:
        return proposal.status.name, 0, 0.0
    v = verifier(family, P, 20000)
    splits = 0
    bound = v.bound

    def counted(a, b, margin=0.0):
        nonlocal splits
        splits += 1
        return bound(a, b, margin)

    v.bound = counted
    t = time.perf_counter()
    got, bad = v.run(0.0, norm.time(delta), 1e-9)
    elapsed = time.perf_counter() - t
    status = "certified" if got >= 1e-9 else ("undecided" if bad is None else "fails")
    return status, splits, elapsed


def main() -> None:
    warnings.simplefilter("ignore")
    cases = [(name, sys, 0.95 * sd.periodic_hold_limit(sys)) for name, sys, cheap in plants() if cheap]
    cases += [(f"stiff fast={fast:g}", stiff(fast), 1.6) for fast in (10, 1e2, 1e3, 1e4)]
    cases += [(name, sys, 0.9 * sd.periodic_hold_limit(sys)) for name, sys in random_loops(6)]
    print(f"{'loop':28s} {'hold':>7s} {'norm bound (before)':>30s} {'all bounds (ours)':>30s} {'ratio':>7s}")
    for name, sys, delta in cases:
        s0, n0, t0 = check(sys, delta, NormOnly)
        s1, n1, t1 = check(sys, delta, _interval.Verifier)
        print(f"{name:28s} {delta:7.3f} {s0:>10s} {n0:7d} {t0:8.3f} s   {s1:>10s} {n1:7d} {t1:8.3f} s "
              f"{t0 / t1 if t1 > 0 else float('nan'):6.1f}x")
    print()
    print(f"{'lifted_hold_limit':28s} {'before':>22s} {'ours':>22s}")
    for name, sys in [(f"stiff fast={fast:g}", stiff(fast)) for fast in (10, 1e2, 1e3, 1e4)]:
        row = []
        for verifier in (NormOnly, _interval.Verifier):
            _interval.Verifier, saved = verifier, _interval.Verifier
            try:
                t = time.perf_counter()
                res = sd.lifted_hold_limit(sys, 0.01)
                row.append(f"{res.delta:5.2f} {res.certificate.form.name:7s} {time.perf_counter() - t:6.2f} s")
            finally:
                _interval.Verifier = saved
        print(f"{name:28s} {row[0]:>22s} {row[1]:>22s}")


if __name__ == "__main__":
    main()
