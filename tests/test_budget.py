"""One deadline: a spent budget is BUDGET_SPENT, never NOT_FEASIBLE, and nested searches share it."""

import control
import numpy as np
import pytest

import sampledata as sd


def _random_loop(seed: int, inputs: int) -> sd.SampledDataSystem:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(6)
    B = rng.normal(size=(6, inputs))
    K = control.lqr(A, B, np.eye(6), np.eye(inputs))[0]
    return sd.SampledDataSystem(control.ss(A, B, np.eye(6), 0), K)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_spent_budget_is_not_infeasibility(seed):
    # the audit: with time_limit=1e-6 the only probe was BUDGET_SPENT, yet the result said not feasible
    sys = _random_loop(seed, inputs=2)
    res = sd.lk_hold_limit(sys, time_limit=1e-6)
    assert [p.kind for p in res.probes] == [sd.ProbeKind.BUDGET]
    assert res.certificate.status is sd.Status.BUDGET_SPENT and not res.certified and res.delta == 0
    assert sd.lk_hold_limit(sys).certified  # the unbounded search certifies something
    hinf = sd.hinf_hold_limit(sys, gamma=100.0, time_limit=1e-6)
    assert hinf.certificate.status is sd.Status.BUDGET_SPENT


def test_a_nested_search_runs_on_what_is_left():
    # lifted_hold_limit used to start Prop. 2's search with a fresh clock: up to twice the limit
    sys = _random_loop(3, inputs=1)
    res = sd.lifted_hold_limit(sys, time_limit=1e-6)
    assert res.certificate.status is sd.Status.BUDGET_SPENT
    assert [p.kind for p in res.probes] == [sd.ProbeKind.BUDGET]  # no Prop. 2 probe started after it


def test_an_ample_budget_changes_nothing():
    sys = _random_loop(4, inputs=2)
    assert sd.lk_hold_limit(sys, time_limit=600).delta == sd.lk_hold_limit(sys).delta
