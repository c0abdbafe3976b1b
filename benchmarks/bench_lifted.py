"""Speed of the lifted-map search against the search it replaced, in one process.

    python benchmarks/bench_lifted.py            # everything (the 39-state baseline takes about half an hour)
    python benchmarks/bench_lifted.py --quick    # prints the recorded 39-state baseline instead, marked so

Baseline ("before"): the search as it was before the dense solver: Prop. 2's
limit first, its P checked as a lifted certificate, then bisection upward to
the exact periodic limit, every SDP through cvxpy and Clarabel. Ours: the
default :func:`sampledata.lifted_hold_limit` (the dense interior-point method
of ``sampledata.lmi.dense``, a descent from the exact periodic limit). Both
verify every P with the same numpy interval check. Also the reaction-delay
form beside the exact delayed periodic limit and the LK delay certificate.
"""

from __future__ import annotations

import argparse
import warnings

import sampledata as sd
from bench_core import plants, timed
from sampledata.search import GridSearch, grid_bracket

RES = 0.01
#: The 39-state baseline, measured in issue 11 (one Clarabel SDP about 100 s, about 7 probes).
RECORDED_BASELINE_39 = (1.66, 1800.0)


def before(sys):
    """The lifted search as it was: Prop. 2 first, then bisection upward with Clarabel."""
    upper, res, j_max = grid_bracket(sys, RES, None, None)
    grid = GridSearch(res)
    lk = sd.lk_hold_limit(sys, RES, upper=upper)
    cands = [lk.certificate.matrices["P"]] if lk.certified else []

    def certify(j):
        return sd.lifted_certificate(sys, grid.delta(j), solver="CLARABEL", candidates=cands)

    lo = grid.index(lk.delta) if lk.certified else 0
    best = grid.bisect(certify, lo, j_max + 1)
    return best.delta if best is not None else lk.delta


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="print the recorded 39-state baseline instead of running it")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"{'plant':28s} {'what':16s} {'before':>20s} {'ours':>16s} {'ratio':>9s}  exact")
    for name, sys, cheap in plants():
        exact = sd.periodic_hold_limit(sys)
        res, t_ours = timed(sd.lifted_hold_limit, sys, RES)
        if cheap or not args.quick:
            d0, t0 = timed(before, sys)
            base = f"{d0:6.2f} {t0:9.2f} s   "
        else:
            d0, t0 = RECORDED_BASELINE_39
            base = f"{d0:6.2f} {t0:9.0f} s(rec)"
        print(f"{name:28s} {'lifted':16s} {base} {res.delta:6.2f} {t_ours:7.2f} s {t0 / t_ours:8.1f}x  {exact:.4f}")
        for sigma in (0.1, 0.3):
            ex_d = sd.periodic_hold_limit(sys, reaction_delay=sigma)
            lk_d, t_lk = timed(sd.lk_hold_limit, sys, RES, reaction_delay=sigma, upper=ex_d)
            lift_d, t_l = timed(sd.lifted_hold_limit, sys, RES, reaction_delay=sigma)
            print(f"{name:28s} {f'delay {sigma:g} s':16s} LK {lk_d.delta:5.2f} {t_lk:7.2f} s    "
                  f"{lift_d.delta:6.2f} {t_l:7.2f} s {'':9s}  {ex_d:.4f} (delayed periodic)")


if __name__ == "__main__":
    main()
