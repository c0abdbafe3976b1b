"""Speed of the jitter certificate, and the jitter margin J(L) by its three bounds, in one process.

    python benchmarks/bench_jitter.py [--quick]

The certificate: ``lifted_certificate(loop, delta, reaction_delay=sd.Delay.range(tau_min, tau_max))``
(``Form.LIFTED_JITTER``, its SDP by the structured interior-point method) against
the same certificate with the SDP through cvxpy and Clarabel (the plain baseline;
the box check is the same). Issue 23 asks for at most 60 s on the 39-state ring.
The margin: :func:`sampledata.jitter_margin` at period 1 s for a few ``L``
(the lifted bisection, Kao and Lincoln's test, the exact constant-delay bound),
as the table of Cervin et al. 2004; ``--quick`` skips the Clarabel baseline of the
39-state ring (about ten minutes).
"""

from __future__ import annotations

import argparse
import time
import warnings

import sampledata as sd
from bench_core import plants, timed

BOXES = {"classic (2 states)": (1.0, 0.1, 0.3), "OVM ring n=8 (15 states)": (1.0, 0.1, 0.3),
         "OVM ring n=20 (39 states)": (0.8, 0.0, 0.3)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="no Clarabel baseline for the 39-state ring")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"{'plant':28s} {'box (delta; delays)':22s} {'Clarabel':>24s} {'ours':>24s} {'ratio':>7s}")
    loops = {}
    for name, sys, _ in plants():
        loops[name] = sys
        delta, lo, hi = BOXES[name]
        c1, t1 = timed(sd.lifted_certificate, sys, delta, reaction_delay=sd.Delay.range(lo, hi))
        if args.quick and sys.nstates > 20:
            base, ratio = f"{'skipped':>24s}", ""
        else:
            c0, t0 = timed(sd.lifted_certificate, sys, delta, reaction_delay=sd.Delay.range(lo, hi), solver="CLARABEL")
            base, ratio = f"{c0.status.name:>14s} {t0:7.2f} s", f"{t0 / t1:6.1f}x"
        print(f"{name:28s} {f'{delta:g}; [{lo:g}, {hi:g}]':22s} {base} {c1.status.name:>14s} {t1:7.2f} s {ratio}")
    print()
    print(f"{'plant':28s} {'L':>5s} {'lifted J':>9s} {'Kao-Lincoln J':>14s} {'exact upper':>12s} {'probes':>7s} "
          f"{'time':>9s}")
    for name, sys in loops.items():
        for L in (0.0, 0.1, 0.2, 0.3, 0.5):
            res, t = timed(sd.jitter_margin, sys, L, period=1.0)
            print(f"{name:28s} {L:5.2f} {res.lifted:9.4f} {res.frequency:14.4f} {res.upper:12.4f} "
                  f"{len(res.probes):7d} {t:7.2f} s")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"(total {time.perf_counter() - start:.0f} s)")
