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


def _random_digital_loop(seed: int) -> sd.DigitalLoop:
    rng = np.random.default_rng(seed)
    plant = control.ss(rng.uniform(-1, 1, (2, 2)), rng.uniform(-1, 1, (2, 1)), rng.uniform(-1, 1, (1, 2)), 0)
    controller = control.ss(rng.uniform(-0.5, 0.5, (1, 1)), rng.uniform(-1, 1, (1, 1)), rng.uniform(-1, 1, (1, 1)),
                            rng.uniform(-1, 1, (1, 1)), dt=0.1)
    return sd.DigitalLoop(plant, controller)


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@pytest.mark.parametrize("seed", [2, 3, 6])
def test_random_digital_loops_have_a_budget_too(seed):
    # the random digital loops with a stable hold interval (seeds 2, 3, 6 of this generator)
    loop = _random_digital_loop(seed)
    exact = sd.periodic_hold_limit(loop)
    assert exact > 0
    spent = sd.lifted_hold_limit(loop, time_limit=1e-6)
    assert [p.kind for p in spent.probes] == [sd.ProbeKind.BUDGET]
    assert spent.certificate.status is sd.Status.BUDGET_SPENT and spent.delta == 0
    # a small budget stops the search with a sound answer, never above the exact periodic limit
    res = sd.lifted_hold_limit(loop, time_limit=0.3)
    assert res.delta <= float(exact)
    assert res.certified or res.certificate.status in (sd.Status.BUDGET_SPENT, sd.Status.NOT_VERIFIED,
                                                       sd.Status.NOT_FEASIBLE)


def test_a_spent_budget_says_which():
    # BUDGET_SPENT meant both "the time limit ran out" and "the interval check ran out of splits"
    sys = _random_loop(0, inputs=2)
    for res in (sd.lk_hold_limit(sys, time_limit=1e-6), sd.lifted_hold_limit(sys, time_limit=1e-6),
                sd.hinf_hold_limit(sys, gamma=100.0, time_limit=1e-6)):
        assert res.spent and res.certificate.spent is sd.Spent.TIME
        assert "time limit" in res.certificate.message and "time limit" in res.summary()
    # a stiff loop whose interval check needs about 100 splits at 10 s (tests/test_hardening.py)
    stiff = sd.SampledDataSystem(control.ss([[-1, 20], [0, -2]], [[0], [1]], np.eye(2), 0), [[0, 0.1]])
    split = sd.lifted_certificate(stiff, 10.0, budget=20, rounds=1)
    assert split.status is sd.Status.BUDGET_SPENT and split.spent is sd.Spent.SPLITS
    assert "splits" in split.message and "time" not in split.message
    whole = sd.lifted_hold_limit(stiff, upper=2.0)
    assert not whole.spent and whole.certificate.spent is None
    with pytest.raises(sd.InvalidValueError, match="spent"):
        sd.Certificate(sd.Status.CERTIFIED, 1.0, spent=sd.Spent.TIME)
