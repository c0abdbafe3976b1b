"""One vocabulary: the syntheses' objectives and the cost family's initial covariance (issue 35, item 6)."""

import inspect

import control
import numpy as np
import pytest

import sampledata as sd


@pytest.fixture(scope="module")
def plant():
    return control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)


def test_both_syntheses_call_the_largest_margin_max_margin(plant):
    new = sd.lifted_state_feedback(plant, 1.0)
    assert new.objective == "max_margin" and new.certified
    with pytest.warns(DeprecationWarning, match="max_margin"):
        old = sd.lifted_state_feedback(plant, 1.0, objective="margin")
    assert old.objective == "max_margin" and np.array_equal(old.K, new.K)
    assert sd.lk_state_feedback(plant, 1.0, objective="max_margin").objective == "max_margin"
    with pytest.raises(sd.InvalidValueError, match="objective must be one of"):
        sd.lifted_state_feedback(plant, 1.0, objective="feasible")


def test_the_initial_covariance_is_the_fifth_argument_of_every_cost(plant):
    # held_cost and expected_cost took X0 by position, guaranteed_cost and the random-hold design only by name
    for func in (sd.held_cost, sd.expected_cost, sd.guaranteed_cost, sd.random_hold_state_feedback):
        params = list(inspect.signature(func).parameters.values())
        assert params[4].name == "X0" and params[4].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD, func.__name__
        assert [p.name for p in params[1:3]] == ["Q", "R"], func.__name__
    sys = sd.SampledDataSystem(plant, [[3.75, 11.5]])
    X0 = np.diag([2.0, 0.5])
    by_name = sd.guaranteed_cost(sys, np.eye(2), np.eye(1), 1.0, X0=X0)
    assert by_name.certified and sd.guaranteed_cost(sys, np.eye(2), np.eye(1), 1.0, X0).bound == by_name.bound
    # the bound is trace(P X0) of its own P: a covariance of twice the size doubles it
    assert sd.guaranteed_cost(sys, np.eye(2), np.eye(1), 1.0, 2 * X0).bound == pytest.approx(2 * by_name.bound)
